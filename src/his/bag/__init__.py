"""rosbag2-compatible recording and reading (MCAP storage), without a ROS install.

:class:`BagWriter` records already-serialized (CDR) messages into a bag directory
that ``ros2 bag``, ``rosbags`` and the ``mcap`` tools read; :class:`BagReader`
reads it back, also after the recording process was killed.
:func:`full_definition` builds the embedded message definitions from ``.msg``
files under the ament prefixes.
"""

from his.bag.info import bag_summary, format_summary, reindex
from his.bag.metadata import default_qos
from his.bag.msgdefs import find_msg_file, full_definition
from his.bag.reader import BagReader, TopicInfo
from his.bag.writer import BagWriter

__all__ = [
    'BagReader', 'BagWriter', 'TopicInfo', 'bag_summary', 'default_qos', 'find_msg_file',
    'format_summary', 'full_definition', 'reindex',
]
