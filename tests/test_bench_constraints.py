"""``python -m core.bench constraints``: both steps and the peer, or a note that the peer is absent."""

from __future__ import annotations

import json

from core.bench import constraints as bench


def test_the_constraints_benchmark_reports_the_step_and_the_peer_or_its_absence(capsys):
    assert bench.main(["--samples", "20", "--runs", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["step_ms"] > 0 and out["step_daqp_ms"] > 0 and out["step_rows"] == 21  # 18 + the held-object guard of the 3 resting objects (issue 9)
    if bench._has_pink():
        assert out["peer_pink_daqp_ms"] > 0 and out["peer"].startswith("pink + DAQP")
    else:
        assert out["peer_pink_daqp_ms"] is None and out["peer"] == bench.PINK_ABSENT
    assert bench.main(["--samples", "20", "--runs", "1"]) == 0
    text = capsys.readouterr().out
    assert "full relaxed-hold step" in text and ("peer, same run: pink + DAQP" in text or bench.PINK_ABSENT in text)
    assert "Polishing not needed" not in text
