"""The world the vehicle flies in: its numbers (params), random streams, the fan-row wind
(manageable), the latent effects, aerodynamic drag, and the environment that sums them.
Nothing here knows a vehicle, a controller or a learner.
"""
