"""Flying: trajectories, the pymunk vehicle, the nominal thrust/attitude structure, the
sensors, the measurement/reference signals and the simulator that runs them at their rates.
Imports the world only.
"""
