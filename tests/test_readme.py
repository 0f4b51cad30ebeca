"""The README's Python block runs as a doctest, from the project root."""

import doctest
import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_python_block(monkeypatch):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 1 and ">>>" in blocks[0]
    monkeypatch.chdir(ROOT)
    test = doctest.DocTestParser().get_doctest(blocks[0], {}, "README.md", str(ROOT / "README.md"), 0)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    runner.run(test)
    assert runner.failures == 0 and runner.tries >= 10
    assert os.path.isdir(ROOT / "docs")


def test_readme_is_a_guide():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) < 250
    for phrase in ("this session", "earlier session", "we tried", "it was"):
        assert phrase not in text.lower()
    for link in re.findall(r"\]\(([^)#]+)\)", text):
        assert (ROOT / link).exists(), link
