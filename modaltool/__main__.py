"""``python -m modaltool``."""
from .cli import run

run()
