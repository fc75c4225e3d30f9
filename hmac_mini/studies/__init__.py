"""The book's own studies, kept out of the teaching core: the data and models the book trains,
the Table I protocol and its statistics, the stability check, the synthetic two-source
problem, the real-flight loader and the chapters' blueprints.
"""
