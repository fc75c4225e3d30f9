"""hmac_mini: the small library behind the HMAC book.

The data flows one way through the package:

    trajectories, environment (wind + latent)  ->  flight  ->  flight log
    flight log  ->  residual labels (five-point stencil, eqs. 1 and 11)  ->  datasets
    datasets  ->  feature networks (DAIML, SSML, hierarchical learning)
    feature networks  ->  adaptive controller (eqs. 6-8)  ->  experiment  ->  views (rerun)

Each module is one concept of the paper; chapters import from here and never the other way.
"""

__version__ = "0.1.0"
