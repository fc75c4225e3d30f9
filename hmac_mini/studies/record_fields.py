"""Reading a JSON record by name: :func:`read_field` and :func:`read_fields`, whose errors name
what is missing.

The studies write plain JSON (dicts of lists and numbers), and files written by earlier runs
must still load. The typed readers beside each study (:class:`~hmac_mini.studies.headroom.
results.HeadroomSummary`, :class:`~hmac_mini.studies.regime.regime_map.RegimeMap`,
:func:`~hmac_mini.studies.book.recipe.read_daiml_history`, ...) read that JSON as it is,
through these two: a key the record lacks is a :class:`RecordKeyError` that names the key, the
record and the keys it has.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping


class RecordKeyError(KeyError):
    """A record without a key its reader needs; the message names both."""

    def __str__(self) -> str:
        return str(self.args[0])


def _has(record: Mapping) -> str:
    return ", ".join(map(repr, record)) or "none"


def read_field(record: Mapping, key, what: str):
    """``record[key]``, or a :class:`RecordKeyError` naming ``key``, ``what`` the record is
    (e.g. "the regime map's point 3") and the keys it has."""
    try:
        return record[key]
    except KeyError:
        raise RecordKeyError(
            f"{what} has no {key!r} (it has: {_has(record)}); was it written by another study "
            "or an older version?"
        ) from None
    except TypeError:
        raise RecordKeyError(
            f"{what} should be a mapping with {key!r}, got {type(record).__name__}"
        ) from None


def read_fields(record: Mapping, keys: Iterable[str], what: str) -> dict:
    """``{key: record[key]}`` for every key, or one :class:`RecordKeyError` naming all the
    missing ones (the way to build a dataclass from its record)."""
    keys = list(keys)
    if not isinstance(record, Mapping):
        raise RecordKeyError(f"{what} should be a mapping, got {type(record).__name__}")
    missing = [k for k in keys if k not in record]
    if missing:
        raise RecordKeyError(
            f"{what} has no {', '.join(map(repr, missing))} (it has: {_has(record)})"
        )
    return {k: record[k] for k in keys}
