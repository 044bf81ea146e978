from .training import train, load_model, load_config, resolve_config
