"""Table I in simulation (chapter 7): the protocol (``protocol``), its scenarios, feature
sources, metrics, report, recordings and command line, and the training-seed study."""
