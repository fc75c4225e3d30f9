"""Control: PID, INDI, the composite adaptation law (paper eqs. 7-8), the adaptive controller
(eq. 6), the oracle, the gains and the factory that builds every controller by name.
"""
