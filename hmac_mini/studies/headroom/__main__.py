"""``python -m hmac_mini.studies.headroom``: a world's headroom (:mod:`.headroom`)."""

import sys

from hmac_mini.studies.headroom.headroom import main

sys.exit(main())
