"""The book's own studies, kept out of the teaching core, one subpackage per family:

    book        the book's datasets, its trained models and the training of them (chapters 2-4)
    experiment  Table I: protocol, scenarios, features, metrics, report, recordings, command,
                the training-seed study (chapter 7)
    headroom    the ideal features, the representation check, a world's headroom and the
                frozen headroom files (chapters 2, 4, 5, 7)
    regime      the regime map with ideal features, its Kalman theory and its picture (chapter 7)
    stability   chapter 6's Lyapunov check along a flight, and what the gains alone guarantee
    neuralfly   Neural-Fly's published logs: the loader and its command (chapter 3)

``seed_statistics`` (t-intervals, paired ratios) serves them all.
"""
