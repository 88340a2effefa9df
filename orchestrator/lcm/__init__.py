"""The LCM runtime: typed messages, FMUs as LCM nodes, supervised launch (docs/lcm.md).

Everything here imports `lcm`; nothing outside the LCM commands imports this package."""
