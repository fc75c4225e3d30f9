"""Neural-Fly's published flight logs (chapter 3): the loader (``logs``) and the command that
compares the book's learners on them (``command``, ``python -m hmac_mini.neuralfly``)."""
