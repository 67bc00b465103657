"""Mean-value model of the CAT 3176B hybrid test bed (thesis Ch. 2-5).

Physics, steady state, linearisation, identification. No ROS imports.
"""
