"""Plant simulator node.

integrates lambda_model in real or accelerated time and publishes the test-bed topics.
"""
