"""The AMB application layer on top of the engine: our FMUs from the per-user cache, the
levitated start, saturation/contact events, and the analyses (analyze, describe, sync, balance,
AMB plots). It may use the engine, the components, the FMU build step and the machine data.
"""
