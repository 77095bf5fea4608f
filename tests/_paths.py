"""Where the project's own data lives: the public maps shipped in data/maps/ of the checkout."""

from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / "data"
MOVINGAI_DIR = DATA / "maps" / "movingai"
ROS_DIR = DATA / "maps" / "ros"
