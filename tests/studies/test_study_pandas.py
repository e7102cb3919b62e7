"""``study.load(out).to_pandas()`` works after ``pip install ".[study]"`` (pandas is in
the extra) and gives the same table as pyarrow's own rows."""

from __future__ import annotations

import math

import pytest

from planner import GraspAnalysis, basis_search, load_hand
from planner.studies import study

STUDY = """name = "pandas-check"
[grid]
hand = ["paper-2f"]
gravity = ["none"]
method = ["basis"]
[workspace]
kind = "list"
points = [[-0.02, 0.07], [-0.01, 0.07], [0.5, 0.5]]
"""


def test_study_table_to_pandas(tmp_path):
    pd = pytest.importorskip("pandas")
    (tmp_path / "s.toml").write_text(STUDY)
    study.run(tmp_path / "s.toml", tmp_path / "out", workers=1, quiet=True)
    table = study.load(tmp_path / "out")
    df = table.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == table.column_names and len(df) == table.num_rows == 3
    rows = table.to_pylist()
    for j, row in enumerate(rows):
        for name in ("x", "y", "status", "w_bar", "f_hat"):
            a, b = df[name].iloc[j], row[name]
            if b is None:  # a null measure (the unreachable pose) is missing in pandas
                assert a is None or (isinstance(a, float) and math.isnan(a))
            else:
                assert a == b
    # the values are the API's own
    first = basis_search(GraspAnalysis.at(load_hand("paper-2f"), [-0.02, 0.07]))
    assert df["w_bar"].iloc[0] == pytest.approx(first.w_bar, rel=1e-9)
    assert df["status"].iloc[2] == "error" and df["w_bar"].isna().iloc[2]
