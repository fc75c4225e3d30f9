"""Learning the features: the phi networks, clipped least squares, DAIML, SSML, hierarchical
iterative learning, the same learners for k models at once (lockstep), adapt-then-predict
evaluation and model files.
"""
