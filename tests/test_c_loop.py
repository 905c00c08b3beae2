"""The FOFA loop against an independent implementation in C (``benchmarks/c/fofa_loop.c``),
where a C compiler is installed: one run of FOFA on sine2 (20 s, the default plant and
controller), the same inputs, the whole accumulator compared bit for bit. The C loop is written
from the equations in the package's order of operations, so any change of the exact loop's
arithmetic shows here as well as in the stored studies."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import c_loop  # noqa: E402

pytestmark = pytest.mark.skipif(c_loop.compiler() is None, reason="no C compiler on the PATH")


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    directory = tmp_path_factory.mktemp("c_loop")
    args, package_acc = c_loop.loop_arguments()
    c_loop.write_inputs(directory, args)
    return directory, c_loop.build(directory, "O2"), package_acc


def test_the_c_loop_gives_the_packages_accumulator_bit_for_bit(case):
    directory, exe, package_acc = case
    out = c_loop.run_c(exe, directory)
    assert out["status"] == 0 and out["n_valid"] == 40_001
    assert c_loop.differences(package_acc, out["acc"]) == []


def test_the_comparison_sees_a_change_of_one_unit_in_the_last_place(case, tmp_path):
    """k1 one ulp up in the C loop's inputs: the runs part, and the comparison says so."""
    directory, exe, package_acc = case
    for f in directory.glob("*.bin"):
        (tmp_path / f.name).write_bytes(f.read_bytes())
    cp = np.fromfile(tmp_path / "cp.bin")
    k1 = c_loop.hs.FOFA.SLOTS.k1
    cp[k1] = np.nextafter(cp[k1], np.inf)
    cp.tofile(tmp_path / "cp.bin")
    differ = c_loop.differences(package_acc, c_loop.run_c(exe, tmp_path)["acc"])
    assert {"max_abs_e", "sum_e2", "tv"} <= set(differ)
