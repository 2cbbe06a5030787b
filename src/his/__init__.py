"""his: pure-Python core of the motion-mode energy / active HIS stack.

Nothing in this package imports rclpy or ROS message types; nodes convert
messages to numpy arrays at their boundary (see STYLE.md, house rule 1).
"""

__version__ = '0.1.0'
