"""The README's Speed headline and docs/benchmarks.md are the renderings of the saved benchmark run.

A hand edit of either, or a headline left from an older run, fails here; so does a headline in
docs/bench_runs.json that does not follow from the run's own rows.
"""

import json

import pytest

from bench import report
from bench.config import DOCS, README, RUNS_PATH


@pytest.fixture(scope="module")
def run():
    return report.load_run(RUNS_PATH)


def test_readme_headline_is_the_rendering_of_the_last_run(run):
    assert report.headline_block(README.read_text()) == report.render_headline(run)


def test_saved_headline_follows_from_the_saved_rows(run):
    # through JSON, as saved: tuples become lists, floats round-trip exactly
    assert json.loads(json.dumps(report.headline(run))) == run["headline"]


def test_benchmarks_md_is_the_rendering_of_the_saved_run(run):
    assert (DOCS / "benchmarks.md").read_text() == report.render_report(run, "work_precision.png")


def test_headline_quotes_the_runs_numbers(run):
    """The headline states what the run measured, to the digits it prints."""
    h, text = run["headline"], report.render_headline(run)
    assert h["date"] in text and h["commit"] in text
    for r in h["default"]["vs_peer"].values():
        assert f"{r:.2g}x" in text
    assert f"{h['fracture_map']['two_workers']:.1f} scenes/s" in text
    assert f"{h['compile']['cold']['rosenbrock']:.1f} s" in text


def test_earlier_runs_keep_their_headlines():
    """A new run keeps the earlier runs' history and adds the replaced run's own headline."""
    old = {"headline": {"date": "d2"}, "history": [{"date": "d1"}], "rows": []}
    new = report.with_history({"headline": {"date": "d3"}}, old)
    assert [e["date"] for e in new["history"]] == ["d1", "d2"]
    assert report.with_history({"headline": {"date": "d1"}}, None)["history"] == []


def test_readme_block_is_replaced_between_the_markers_only():
    text = f"before\n{report.HEADLINE_START}\nold\n{report.HEADLINE_END}\nafter\n"
    block = f"{report.HEADLINE_START}\nnew\n{report.HEADLINE_END}"
    assert report.with_headline(text, block) == f"before\n{block}\nafter\n"
    for bad in ("no markers\n", text + text):
        with pytest.raises(ValueError, match="not there exactly once"):
            report.headline_block(bad)
