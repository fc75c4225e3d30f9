"""What ideal features say about a world (chapters 2, 4, 5, 7): the ideal features, the
representation check, a world's headroom (``python -m hmac_mini.studies.headroom``) and the
frozen headroom files (``frozen_headroom/``)."""
