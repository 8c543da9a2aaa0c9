"""The study's and the tuning's results as frozen records: read-only at every level, their JSON
the one the command line made of the plain dicts they replace (same keys, same order, same
values), an optional entry absent rather than null, unknown keys refused, and the report's
Reproduction chapter and the terminal text rendered from a record as from those dicts."""

import dataclasses
import json

import matplotlib.pyplot as plt
import pytest

from analysis.design.tuning import Limits, TuneRecord, tune_summary
from analysis.report.reproduction import chapter_reproduction
from analysis.report.study_text import text_lines
from analysis.study import reproduce as reproduce_module
from analysis.study.claims import ClaimRecord, verdict
from analysis.study.experiment import BaselineTuningRecord, TunedBaselineRecord
from analysis.study.reproduce import ReadingRecord, ReproductionRecord, reproduce
from quadload.cli import _clean, _json_default
from quadload.records import Record

T_FINAL = 11.0  # window 10-11 s: one short run per setup; the records' form is tested here


@pytest.fixture(scope="module")
def study():
    """One reading, one seed, every step (causes, tuning, sensitivity), and the baselines'
    tuning the study made, caught on its way in."""
    tunings = []
    real = reproduce_module.tune_baselines

    def spy(*args, **kwargs):
        tunings.append(real(*args, **kwargs))
        return tunings[-1]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(reproduce_module, "tune_baselines", spy)
        rec = reproduce(["project"], runs=1, seed=3, t_final=T_FINAL, tuning_seeds=1)
    assert len(tunings) == 1
    return rec, tunings[0]


@pytest.fixture(scope="module")
def tune():
    return tune_summary(Limits(), t_final=3.0)


def _as_dicts(obj):
    """The plain nested dicts the study and the tuning returned before they were records."""
    if isinstance(obj, (Record, dict)):
        return {k: _as_dicts(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_as_dicts(v) for v in obj]
    return obj


def _cli_json_text(obj) -> str:
    """The text ``--json`` prints for ``obj`` (``quadload.cli.emit_json``'s path)."""
    return json.dumps(_clean(json.loads(json.dumps(obj, default=_json_default))), indent=2)


def _records(study, tune):
    rec, tuning = study
    reading = rec["readings"]["project"]
    return {"reproduction": rec, "reading": reading, "claim": reading["claims"][0],
            "tuning": tuning, "tuned baseline": next(iter(tuning["baselines"].values())),
            "tune": tune}


def test_every_level_is_a_record(study, tune):
    rec, tuning = study
    assert isinstance(rec, ReproductionRecord) and isinstance(tune, TuneRecord)
    assert all(isinstance(r, ReadingRecord) for r in rec["readings"].values())
    claims = [c for r in rec["readings"].values() for c in r["claims"]]
    assert claims and all(isinstance(c, ClaimRecord) for c in claims)
    assert isinstance(tuning, BaselineTuningRecord) and tuning["baselines"]
    assert all(isinstance(b, TunedBaselineRecord) for b in tuning["baselines"].values())


def test_records_are_frozen(study, tune):
    for what, r in _records(study, tune).items():
        name = next(iter(r))
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(r, name, None)
        with pytest.raises(TypeError):  # a mapping to read, not to write
            r[name] = None
        assert not hasattr(r, "update"), what


def test_json_is_the_dict_it_replaces(study, tune):
    """``to_json()`` gives, as text and key order included, what the command line's JSON path
    makes of the same result as plain dicts (numpy numbers, tuples, non-finite floats, integer
    keys of a real run), and the record through that path gives the same text. (That the
    fields are declared in the dicts' order is shown by the two trees' ``--json`` outputs
    compared byte for byte, and for a claim's verdict entries below.)"""
    for r in (study[0], tune):
        old = _cli_json_text(_as_dicts(r))
        assert json.dumps(r.to_json(), indent=2) == old
        assert _cli_json_text(r) == old
        assert list(r.to_json()) == list(r)  # the JSON's keys: the present fields, in order


def test_a_claims_verdict_entries_are_the_rules_in_its_order(study):
    for c in study[0]["readings"]["project"]["claims"]:
        v = verdict(c["parts"], list(range(c["seeds"])))
        assert [k for k in c if k in v] == list(v)
        assert {k: c[k] for k in v} == v


def test_tuned_baseline_json_leaves_the_controller_out(study):
    tb = next(iter(study[1]["baselines"].values()))
    assert "config" in tb and tb["config"] is not None  # the runs need it
    js = tb.to_json()
    assert "config" not in js and list(js) == [k for k in tb if k != "config"]
    json.dumps(js, allow_nan=False)


def test_an_optional_entry_is_absent_not_null(study):
    rec = study[0]
    reading = rec["readings"]["project"]
    assert "sensitivity" in rec and "vs_tuned_baselines" in reading
    for c in reading["claims"]:  # the factorial's causes, added by replace()
        assert c["causes_seeds"] == len(reading["seeds"]) and "causes" in c.to_json()
    bare = reproduce(["project"], runs=1, seed=3, t_final=T_FINAL,
                     skip=("causes", "tuning", "sensitivity"))
    js = bare.to_json()
    assert "sensitivity" not in bare and "sensitivity" not in js and "files" not in js
    r = bare["readings"]["project"]
    assert "vs_tuned_baselines" not in r and "vs_tuned_baselines" not in js["readings"]["project"]
    assert all("causes" not in c and "causes" not in c.to_json() for c in r["claims"])
    assert [c["holds"] for c in r["claims"]] == [c["holds"] for c in reading["claims"]]


def test_of_takes_the_fields_and_refuses_any_other_key(study, tune):
    for what, r in _records(study, tune).items():
        cls = type(r)
        again = cls.of(dict(r))
        assert again.to_json() == r.to_json() and list(again) == list(r), what
        with pytest.raises(TypeError, match="bogus"):
            cls.of({**r, "bogus": 1})
        first = next(iter(r))
        with pytest.raises(TypeError):  # a required field missing
            cls.of({k: v for k, v in r.items() if k != first})


def _without_callables(obj):
    if isinstance(obj, dict):
        return {k: _without_callables(v) for k, v in obj.items() if not callable(v)}
    if isinstance(obj, list):
        return [_without_callables(v) for v in obj]
    return obj


def test_reproduction_chapter_and_text_render_from_the_record(study):
    rec = study[0]
    ch = chapter_reproduction({"reproduction": rec})
    assert _without_callables(ch) == _without_callables(
        chapter_reproduction({"reproduction": _as_dicts(rec)}))
    verdicts = next(b for b in ch["blocks"] if b["kind"] == "table"
                    and b["header"][:2] == ["Claim", "Statement"])
    assert len(verdicts["rows"]) == len(rec["paper"]["claims"])
    fig = next(b for b in ch["blocks"] if b["kind"] == "figure")["make"]()
    assert fig.axes
    plt.close(fig)
    assert text_lines(rec) == text_lines(_as_dicts(rec))
