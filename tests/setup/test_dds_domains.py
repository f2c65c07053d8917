"""The DDS domains tests reserve (``support.domains``): no two holders share one, whether they
are tests of one run, workers or pytest runs of two checkouts (a lock file per id). Here the
lock files live in this test's own folder, so no other run on the machine takes part."""

from __future__ import annotations

import pytest

import support.domains as domains_module
from support.domains import PRIVATE_DOMAINS, TEST_DOMAINS, _try_lock, reserved_domains


@pytest.fixture(autouse=True)
def own_lock_folder(tmp_path, monkeypatch):
    monkeypatch.setattr(domains_module, "_LOCK_DIR", tmp_path)


def test_a_held_domain_goes_to_no_other_holder_until_it_is_released():
    with reserved_domains(1, domains=TEST_DOMAINS, start=40) as [first]:
        assert first == TEST_DOMAINS[40]
        assert _try_lock(first) is None  # a second holder (a new open file) is refused
        with reserved_domains(1, domains=TEST_DOMAINS, start=40) as [second]:
            assert second == TEST_DOMAINS[41]  # the next free one
    again = _try_lock(first)
    assert again is not None  # released on exit
    again.close()


def test_the_search_wraps_around_its_range():
    last = len(TEST_DOMAINS) - 1
    with reserved_domains(1, domains=TEST_DOMAINS, start=last) as [held]:
        assert held == TEST_DOMAINS[last]
        with reserved_domains(1, domains=TEST_DOMAINS, start=last) as [wrapped]:
            assert wrapped == TEST_DOMAINS[0]


def test_several_domains_at_once_are_distinct_and_from_their_range():
    with reserved_domains(3) as held:
        assert held == list(PRIVATE_DOMAINS[:3])
