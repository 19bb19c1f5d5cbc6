"""Where the tests find the checkout's files."""
from pathlib import Path

#: The repository root (the checkout the tests run from).
ROOT = Path(__file__).resolve().parents[2]
