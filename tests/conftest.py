"""Shared pytest setup for every tier.

Each test run gets a ROS_DOMAIN_ID of its own and localhost-only discovery, set here before any
test module imports rclpy, so that concurrent runs on one machine never see each other.
"""

import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / 'config'
ROBOTS = CONFIG / 'robots'

if 'REDELTA_TEST_DOMAIN_ID' not in os.environ:
    # Valid localhost domain ids go up to 232; 10..209 keeps clear of the default 0.
    os.environ['REDELTA_TEST_DOMAIN_ID'] = str(10 + os.getpid() % 200)
os.environ['ROS_DOMAIN_ID'] = os.environ['REDELTA_TEST_DOMAIN_ID']
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('MPLBACKEND', 'Agg')

sys.path.insert(0, str(Path(__file__).resolve().parent))
