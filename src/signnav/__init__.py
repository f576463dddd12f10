"""signnav: signage-driven robot navigation in large indoor buildings."""

__version__ = "0.1.0"
