"""``python -m hmac_mini.neuralfly``: the command line of Neural-Fly's real flights (:mod:`hmac_mini.studies.neuralfly`)."""

from hmac_mini.studies.neuralfly import main

if __name__ == "__main__":
    raise SystemExit(main())
