"""Chapter 6's stability argument: the Lyapunov check along a flight (``lyapunov``) and what
the gains alone guarantee (``bounds``)."""
