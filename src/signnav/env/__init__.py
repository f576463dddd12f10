"""The standard interface: the Gymnasium environment ``SignNav-v0`` and its batched vector form."""

from signnav.env.data import Dataset
from signnav.env.signnav_env import SignNavEnv, make_sim_config, observation_space

__all__ = ["Dataset", "SignNavEnv", "make_sim_config", "observation_space"]
