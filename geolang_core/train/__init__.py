"""Training GeoLanG: configuration, optimiser and schedule, the (distributed) loop, curves."""

from geolang_core.train.config import PAPER_LR, TrainConfig, load_config
from geolang_core.train.engine import train

__all__ = ['PAPER_LR', 'TrainConfig', 'load_config', 'train']
