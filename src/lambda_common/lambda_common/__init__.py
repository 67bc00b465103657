"""Shared foundations of the lambda-testbed nodes.

The topic contract (:mod:`lambda_common.contract`), the process runtime (:mod:`lambda_common.runtime`),
diagnostics (:mod:`lambda_common.diagnostics`) and the in-process test harness
(:mod:`lambda_common.testing`).
"""
