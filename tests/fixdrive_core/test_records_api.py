"""The records façade and its agreement with stlrobust's signal table."""

from __future__ import annotations

import subprocess
import sys

import fixdrive_core.records as records
from fixdrive_core.records.signals import LAWBREAKER_SIGNAL_NAMES, RTAMT_NAMES, SIGNAL_NAMES
from stlrobust.dialects.lawbreaker.signals import LAWBREAKER_SIGNALS


def test_every_export_resolves():
    for name in records._EXPORTS:
        assert getattr(records, name) is not None, name
    assert records.DEFAULT_PROFILE in records.PROFILES


def test_importing_the_package_does_no_work():
    code = (
        "import sys, fixdrive_core.records; "
        "print(sorted(m for m in sys.modules if m.startswith('fixdrive_core.records.') or m == 'numpy'))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_signal_names_are_the_spec_language_names():
    # the converter's names are exactly the names specs are checked against, and the rtamt
    # variables are the ones stlrobust prints for LawBreaker
    assert set(SIGNAL_NAMES) == set(LAWBREAKER_SIGNALS)
    assert len(LAWBREAKER_SIGNAL_NAMES) == 49 and set(LAWBREAKER_SIGNAL_NAMES) == set(SIGNAL_NAMES) - {"dest"}
    for name, rtamt_name in RTAMT_NAMES.items():
        assert LAWBREAKER_SIGNALS[name].monitor_name == rtamt_name, name
