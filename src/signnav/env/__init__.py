"""The standard interface: the Gymnasium environment ``SignNav-v0`` and its batched vector form, both over one
validated :class:`EnvConfig`."""

from signnav.env.config import EnvConfig, sim_config
from signnav.env.data import Dataset
from signnav.env.signnav_env import SignNavEnv, observation_space, observation_spec

__all__ = ["Dataset", "EnvConfig", "SignNavEnv", "observation_space", "observation_spec", "sim_config"]
