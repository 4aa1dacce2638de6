"""One config system: strict pydantic models loaded from YAML under configs/."""

from medirl.config.base import ConfigError, StrictModel, build_config, dump_yaml

__all__ = ["ConfigError", "StrictModel", "build_config", "dump_yaml"]
