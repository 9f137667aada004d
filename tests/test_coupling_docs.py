"""The examples in docs/coupling.md run and their assertions hold."""

import pathlib
import re

DOC = pathlib.Path(__file__).resolve().parents[1] / "docs" / "coupling.md"


def test_docs_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert blocks
    namespace: dict = {}
    for code in blocks:
        exec(compile(code, str(DOC), "exec"), namespace)
    assert namespace["H"].shape == (4, 300, 6, 6)
    assert namespace["lam"].shape == (4, 300, 6)
