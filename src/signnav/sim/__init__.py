"""The robot in the building: agent motion and collision (rendering, hints and the oracle come with issue 3)."""
