"""Robust tuning of a controller design over an uncertainty set (``amb-cosim tune``)."""
