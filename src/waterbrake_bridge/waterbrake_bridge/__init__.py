"""Water-brake load profiles.

(steps, ramps, propeller law, recorded traces), their validation, and the set-point bridge node.
"""
