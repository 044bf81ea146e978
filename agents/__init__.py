"""PPO gain scheduling on ``Chattering-v0``: training, the learned-versus-HB comparison, the demo."""

from .training import load_config, load_model, resolve_config, train

__all__ = ["train", "load_model", "load_config", "resolve_config"]
