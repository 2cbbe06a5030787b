"""Node-side glue of the HIS stack: everything that touches rclpy or messages."""
