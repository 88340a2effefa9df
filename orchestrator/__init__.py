"""dany: co-simulation and hardware runtime for small servo-driven biped robots."""

__version__ = "0.1.0"
