"""``python -m hmac_mini.experiment``: the command line of the Table I experiment
(:mod:`hmac_mini.studies.experiment_cli`, protocol in :mod:`hmac_mini.studies.experiment`)."""

from hmac_mini.studies.experiment_cli import main

if __name__ == "__main__":
    raise SystemExit(main())
