"""Reading a study's JSON record by name: :func:`read_field`, and an error naming what is missing.

The studies write plain JSON (dicts of lists and numbers), and files written by earlier runs
must still load. The typed readers beside each study (:class:`~hmac_mini.studies.headroom.
headroom.HeadroomSummary`, :class:`~hmac_mini.studies.regime.regime_map.RegimeMap`, ...) wrap
that JSON as it is and read it through :func:`read_field`: a key the record lacks is a
:class:`RecordKeyError` that names the key, the record and the keys it has.
"""

from __future__ import annotations

from collections.abc import Mapping


class RecordKeyError(KeyError):
    """A study record without a key its reader needs; the message names both."""

    def __str__(self) -> str:
        return str(self.args[0])


def read_field(record: Mapping, key, what: str):
    """``record[key]``, or a :class:`RecordKeyError` naming ``key``, ``what`` the record is
    (e.g. "the regime map's point 3") and the keys it has."""
    try:
        return record[key]
    except KeyError:
        keys = ", ".join(map(repr, record)) or "none"
        raise RecordKeyError(
            f"{what} has no {key!r} (it has: {keys}); was it written by another study or an "
            "older version?"
        ) from None
    except TypeError:
        raise RecordKeyError(
            f"{what} should be a mapping with {key!r}, got {type(record).__name__}"
        ) from None
