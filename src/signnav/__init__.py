"""signnav: signage-driven robot navigation in large indoor buildings.

Importing signnav registers the Gymnasium environment ``SignNav-v0`` (``gymnasium.make("SignNav-v0",
data=DIR, split="val_unseen")``; ``gymnasium.make("signnav:SignNav-v0", ...)`` imports signnav itself).
"""

__version__ = "0.1.0"


def _register() -> None:
    try:
        import gymnasium
    except ImportError:  # pragma: no cover - gymnasium is a dependency; keep the core importable without it
        return
    if "SignNav-v0" not in gymnasium.registry:
        gymnasium.register(id="SignNav-v0", entry_point="signnav.env.signnav_env:SignNavEnv")
        gymnasium.register(
            id="SignNavVector-v0",
            entry_point="signnav.env.signnav_env:SignNavEnv",
            vector_entry_point="signnav.env.vector:BatchedSignNavEnv",
        )


_register()
