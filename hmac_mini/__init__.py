"""hmac_mini: the small library behind the HMAC book.

One subpackage per stage, in the order the data flows; nothing in an earlier stage imports a
later one:

    world     the wind (manageable w_m), the latent effects (w_r), drag, the environment
    flight    trajectories, the vehicle, sensors, the simulator  ->  flight logs
    data      labels y and inputs x (five-point stencil, paper eqs. 1, 10, 11)  ->  datasets
    learning  the phi networks, DAIML, SSML, hierarchical learning (paper Sec. III)
    control   PID, INDI, the composite adaptation law and the adaptive controller (eqs. 6-8)
    views     pictures, through rerun

``studies`` holds the book's own studies (its data and models, the Table I experiment, the
stability check), ``bench`` the speed figures. Chapters import from here, never the other way.
"""

__version__ = "0.1.0"
