"""rosbag2 bags of rudder_fd: write a simulated sample stream, read bags back."""
from __future__ import annotations

from rudder_fd.bag.reader import Bag, BagMessage, TopicSummary, open_bag, read_truth
from rudder_fd.bag.writer import DEFAULT_START_NS, DEFAULT_TOPICS, STORAGES, BagWriter

__all__ = ['DEFAULT_START_NS', 'DEFAULT_TOPICS', 'STORAGES', 'Bag', 'BagMessage', 'BagWriter',
           'TopicSummary', 'open_bag', 'read_truth']
