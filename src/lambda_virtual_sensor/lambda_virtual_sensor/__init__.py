"""Virtual lambda sensors.

(thesis Ch. 2 four-input adaptive estimator, Sec. 4.5 N_tc-only estimator) and their node.
"""
