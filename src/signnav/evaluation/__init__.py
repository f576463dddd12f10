"""Measurement: the episode metrics of the paper as pure functions over numpy arrays (``metrics``)."""
