"""The digest of the code a sweep's rows record: any edit of a package's source changes it."""

from __future__ import annotations

import pytest

from helix_experiments import code_digest as digest_module


@pytest.fixture
def package(tmp_path, monkeypatch):
    """A package ``digest_probe`` (two modules, one in a subpackage) as the only one digested."""
    root = tmp_path / "digest_probe"
    (root / "sub").mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (root / "sub" / "__init__.py").write_text("")
    (root / "sub" / "law.py").write_text("GAIN = 1.0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(digest_module, "PACKAGES", ("digest_probe",))
    digest_module.code_digest.cache_clear()
    yield root
    digest_module.code_digest.cache_clear()


def _fresh_digest() -> str:
    digest_module.code_digest.cache_clear()
    return digest_module.code_digest()


def test_the_digest_follows_every_edit_of_the_sources_and_nothing_else(package):
    first = _fresh_digest()
    assert len(first) == 12 and int(first, 16) >= 0
    assert _fresh_digest() == first
    (package / "notes.txt").write_text("not code")
    assert _fresh_digest() == first
    (package / "sub" / "law.py").write_text("GAIN = 1.0  # a comment\n")
    commented = _fresh_digest()
    assert commented != first
    (package / "sub" / "law.py").rename(package / "law.py")  # the same bytes elsewhere
    assert _fresh_digest() not in (first, commented)


def test_the_shipped_packages_have_a_digest():
    digest_module.code_digest.cache_clear()
    assert len(digest_module.code_digest()) == 12
