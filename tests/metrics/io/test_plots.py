"""leaderboard.png is a PNG with a bar per (agent, suite)."""

from metrics.io.plots import plot_leaderboard


def test_png_written(tmp_path):
    path = tmp_path / "leaderboard.png"
    plot_leaderboard(path, [("expert", "longest6-like", 70.0, 3.0),
                            ("rule_based", "longest6-like", 40.0, float("nan")),
                            ("expert", "town05-short", 80.0, 1.0)])
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["leaderboard.png"]
