"""Learning the features: the phi networks, clipped least squares, DAIML, SSML, hierarchical
iterative learning, adapt-then-predict evaluation and model files.
"""
