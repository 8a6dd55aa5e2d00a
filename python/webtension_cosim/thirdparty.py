"""Package a pythonfmu model (e.g. the third-party plant in tests/third_party/) as an FMU.

pythonfmu writes a ModelStructure without ``dependencies``, which in FMI 2.0
means "every output depends on every input".  This plant's outputs are
functions of its state only (doStep integrates; get returns the state), so
after building we declare that truthfully with ``dependencies=""``, as
INTERFACE.md asks of any plant.  Without it the master would (rightly) refuse
the loop plant <-> controller as an algebraic loop.
"""

from __future__ import annotations

import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path


def declare_no_feedthrough(fmu: Path):
    """Rewrite modelDescription.xml so that no output depends directly on an input."""
    fmu = Path(fmu)
    with zipfile.ZipFile(fmu) as zf:
        entries = [(i, zf.read(i.filename)) for i in zf.infolist()]
    out = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
        for info, data in entries:
            if info.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                for u in root.find("ModelStructure").iter("Unknown"):
                    u.set("dependencies", "")
                    u.attrib.pop("dependenciesKind", None)
                data = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
            zf.writestr(info, data)
    out.replace(fmu)


def build_pythonfmu(source, dest_dir) -> Path:
    """Build the pythonfmu class in ``source`` (a .py file) into ``dest_dir``; the FMU's path.

    Its outputs are declared free of direct feedthrough (see above): use it only for a
    model whose outputs depend on its state alone.
    """
    from pythonfmu.builder import FmuBuilder

    dest_dir = Path(dest_dir)
    dest_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / Path(source).name
        shutil.copy(source, src)
        fmu = Path(FmuBuilder.build_FMU(src, dest=dest_dir))
    declare_no_feedthrough(fmu)
    return fmu
