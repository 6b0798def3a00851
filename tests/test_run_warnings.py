"""The warning lines of ``pipeline run``: each names experiment and simulation, identical lines
are not repeated, and a swept family prints one line per warning kind with its count."""

from pipeline.run_warnings import warning_kind, warning_lines

DELTA = "the delta-correction is {} of the zeroth order (profile) > 0.0714 = 3 epsilon: not small"
SPEED = "U/c = {} > 0.5: the flow speed is comparable to the wave speed"


def test_every_line_names_experiment_and_simulation_and_none_repeats():
    lines = warning_lines(
        "carotid",
        {"zeroth": [], "delta": [DELTA.format(0.0911)], "delta_epsilon": [DELTA.format(0.0911), DELTA.format(0.0911)]},
    )
    assert lines == [f"carotid/delta: {DELTA.format(0.0911)}", f"carotid/delta_epsilon: {DELTA.format(0.0911)}"]


def test_a_network_vessel_stays_named():
    w = "vessel 'aorta': " + SPEED.format(0.7)
    assert warning_lines("adan", {"set": [w]}) == [f"adan/set: {w}"]


def test_a_swept_family_prints_one_line_per_kind_with_its_count():
    results = {f"delta-a15-{i}": [] for i in range(7)}
    for i, r in ((4, 0.63), (5, 1.05), (6, 2.02)):
        results[f"delta-a15-{i}"] = [SPEED.format(r), DELTA.format(0.1 * i)]
    results["delta-a15-3"] = [DELTA.format(0.3)]
    results["single"] = [SPEED.format(0.9)]
    lines = warning_lines("regime", results)
    assert len(lines) == 3  # the family's two kinds, and the single run's own line
    speed = next(ln for ln in lines if "U/c" in ln and "delta-a15" in ln)
    assert speed.startswith("regime/delta-a15-0 … delta-a15-6: 3 of 7 runs (delta-a15-4, delta-a15-5, delta-a15-6)")
    assert SPEED.format(0.63) in speed and "summary.json" in speed
    delta = next(ln for ln in lines if "delta-correction" in ln)
    assert "4 of 7 runs (delta-a15-3, delta-a15-4, delta-a15-5, delta-a15-6)" in delta
    assert f"regime/single: {SPEED.format(0.9)}" in lines


def test_one_run_of_a_family_warning_alone_keeps_its_own_line():
    results = {f"f-{i}": [] for i in range(3)}
    results["f-2"] = [SPEED.format(0.8)]
    assert warning_lines("e", results) == [f"e/f-2: {SPEED.format(0.8)}"]


def test_a_kind_differs_only_in_its_numbers():
    assert warning_kind(SPEED.format(0.63)) == warning_kind(SPEED.format(2.02e-3))
    assert warning_kind(SPEED.format(0.63)) != warning_kind(DELTA.format(0.63))
