"""The one-sentence summaries ``ultrafine blocks`` shows for each block type."""

from __future__ import annotations

import inspect

import pytest

from ultrafine.runtime.catalog import as_text, catalog, summary
from ultrafine.runtime.registry import builtin_blocks


@pytest.mark.parametrize("name", sorted(builtin_blocks()))
def test_every_block_summary_is_a_whole_sentence_without_backticks(name):
    text = catalog()[name]["doc"]
    assert text, f"{name} has no docstring"
    assert text[-1] in ".!?", f"{name}: {text!r} stops mid-sentence"
    assert "`" not in text and "\n" not in text
    first_line = inspect.getdoc(builtin_blocks()[name]).splitlines()[0]
    assert text.startswith(first_line.replace("``", "").replace("`", "")[:20])


def test_the_text_listing_prints_the_summary():
    text = as_text(catalog())
    assert (
        "Batcher: Windows [k dT, (k+1) dT) of events, emitted as soon as a packet shows the "
        "window is complete; empty windows are emitted too (a quiet sky is not a lost one).\n"
    ) in text


def test_a_summary_joins_wrapped_lines_and_stops_at_the_first_sentence():
    doc = """Keeps an event if a neighbour fired within ``dt_us``
    before it. Exact, and vectorised.

    More detail.
    """
    assert summary(doc) == "Keeps an event if a neighbour fired within dt_us before it."


def test_decimals_file_names_and_abbreviations_do_not_end_a_sentence():
    assert summary("Paper section 4.4: gain 0.5 (NOTES.md), e.g. a star. Rest.") == (
        "Paper section 4.4: gain 0.5 (NOTES.md), e.g. a star."
    )
    assert summary("Compare with i.e. the `truth` and cf. section 2! Then more.") == (
        "Compare with i.e. the truth and cf. section 2!"
    )
    assert summary("Is it stable? Yes.") == "Is it stable?"


def test_no_sentence_end_gives_the_whole_first_paragraph():
    paragraph = "Over graph time after\n``settle_s``:\n\nrows"
    assert summary(paragraph) == "Over graph time after settle_s:"
    assert summary("") == ""
