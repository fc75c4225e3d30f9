"""``python -m hmac_mini.studies.regime``: the regime map (:mod:`.regime_map`)."""

import sys

from hmac_mini.studies.regime.regime_map import main

sys.exit(main())
