"""Robust-control library.

(mu bounds, D-K iteration), design command and the lifecycle controller node driving the EM
inverter.
"""
