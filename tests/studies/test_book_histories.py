"""The trainings' histories read back from the records a book model's file keeps
(:func:`recipe.read_daiml_history`, :func:`recipe.read_round_histories`): the same histories
the training returned, and a missing key named."""

import json
from types import SimpleNamespace

import pytest

from hmac_mini.learning.daiml import DAIMLHistory
from hmac_mini.learning.hierarchical import RoundHistory
from hmac_mini.learning.ssml import SSMLHistory
from hmac_mini.studies.book import recipe
from hmac_mini.studies.record_fields import RecordKeyError


def _daiml(k=1.0):
    return DAIMLHistory(
        loss_f=[0.5 * k, 0.4],
        discriminator_ce=[1.1, 1.0],
        discriminator_accuracy=[0.4, 0.35],
        check_epochs=[1, 2],
        train_check_loss=[0.6, 0.5],
        validation_loss=[0.7, 0.55],
        best_epoch=2,
    )


def _ssml():
    return SSMLHistory(
        step_loss=[0.3, 0.2],
        step_movement=[0.01, 0.02],
        pass_loss=[0.25],
        pass_movement=[0.03],
        pass_weight=[0.1],
    )


def _stored(history: dict) -> dict:
    return json.loads(json.dumps(history))  # what the model's file gives back


def test_histories_read_back_as_the_training_returned_them():
    nf_history = _stored({"daiml": recipe._daiml_history(_daiml())})  # as train_model writes it
    assert recipe.read_daiml_history(nf_history["daiml"]) == _daiml()
    assert recipe.read_daiml_history(_stored(recipe._daiml_history(DAIMLHistory()))) == (
        DAIMLHistory()
    )
    rounds = [RoundHistory(_ssml(), _daiml(k), 0.02 * k, 0.01 * k) for k in (1.0, 0.5)]
    run = SimpleNamespace(initial_daiml=_daiml(), rounds=rounds)
    hmac_history = _stored(recipe._hierarchical_history(run))
    assert recipe.read_round_histories(hmac_history) == rounds
    assert recipe.read_round_histories({"rounds": []}) == []


def test_a_missing_key_is_named():
    record = recipe._daiml_history(_daiml())
    del record["best_epoch"], record["loss_f"]
    with pytest.raises(RecordKeyError, match="a DAIML history has no 'loss_f', 'best_epoch'"):
        recipe.read_daiml_history(record)
    with pytest.raises(RecordKeyError, match="a hierarchical model's history has no 'rounds'"):
        recipe.read_round_histories({"daiml": {}})
    good = {
        "ssml": _ssml().as_dict(),
        "daiml": _daiml().as_dict(),
        "residual_rms_before": 0.02,
        "residual_rms_after": 0.01,
    }
    late = {k: v for k, v in good.items() if k != "residual_rms_after"}
    with pytest.raises(RecordKeyError, match="round 2 of .* has no 'residual_rms_after'"):
        recipe.read_round_histories({"rounds": [good, late]})
    bad_ssml = dict(good, ssml={k: v for k, v in good["ssml"].items() if k != "pass_weight"})
    with pytest.raises(RecordKeyError, match="an SSML history has no 'pass_weight'"):
        recipe.read_round_histories({"rounds": [bad_ssml]})
