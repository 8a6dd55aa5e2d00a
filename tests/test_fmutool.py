"""fmutool -check (fmu-manipulation-toolbox) reports no errors on either FMU."""

import re
import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.parametrize("index", [0, 1], ids=["WebPlant", "TensionController"])
def test_fmutool_check(fmus, index):
    fmutool = Path(sys.executable).with_name("fmutool")
    proc = subprocess.run([str(fmutool), "-input", fmus[index], "-check"], capture_output=True, text=True, timeout=300)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    errors = [line for line in out.splitlines() if re.search(r"\b(ERROR|FATAL)\b", line)]
    assert not errors, out
    assert "seems to be compliant with FMI-2.0" in out, out  # the XSD conformity check ran and passed
    assert "No semantic error" in out, out
