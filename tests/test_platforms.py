"""The FMUs' platforms (README "Platforms"): what each binary is, exports and needs,
that the win64 binaries behave exactly as the linux64 ones, and that the build is reproducible.

The binaries are read with the system's tools (binutils, mingw-w64's objdump), independently of
the packager's own checks, and driven by a C host (tests/platforms/fmu_host.c) compiled
natively and with mingw-w64, the Windows one run under wine.

These tests need gcc, binutils, mingw-w64, wine64 and valgrind (scripts/setup installs them). Under
``scripts/run-tests`` (WEBTENSION_REQUIRE_PLATFORMS=1) a missing tool or FMU is a failure; in a
plain ``pytest`` run it is a skip with the reason. The reproducibility test rebuilds everything
in another folder (a few minutes); outside run-tests it runs only with
WEBTENSION_TEST_REPRODUCIBLE=1.
"""

from __future__ import annotations

import calendar
import csv
import os
import re
import shutil
import subprocess
import time
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DIST = Path(os.environ.get("WEBTENSION_DIST", REPO / "dist"))
MODELS = ("WebPlant", "TensionController")
REQUIRED = os.environ.get("WEBTENSION_REQUIRE_PLATFORMS") == "1"
G = 9.80665

#: FMI 2.0 Co-Simulation: the common functions and the CS ones (fmi2Functions.h); each binary
#: exports exactly these.
FMI2_FUNCTIONS = frozenset(
    {
        "fmi2GetTypesPlatform",
        "fmi2GetVersion",
        "fmi2SetDebugLogging",
        "fmi2Instantiate",
        "fmi2FreeInstance",
        "fmi2SetupExperiment",
        "fmi2EnterInitializationMode",
        "fmi2ExitInitializationMode",
        "fmi2Terminate",
        "fmi2Reset",
        "fmi2GetReal",
        "fmi2GetInteger",
        "fmi2GetBoolean",
        "fmi2GetString",
        "fmi2SetReal",
        "fmi2SetInteger",
        "fmi2SetBoolean",
        "fmi2SetString",
        "fmi2GetFMUstate",
        "fmi2SetFMUstate",
        "fmi2FreeFMUstate",
        "fmi2SerializedFMUstateSize",
        "fmi2SerializeFMUstate",
        "fmi2DeSerializeFMUstate",
        "fmi2GetDirectionalDerivative",
        "fmi2SetRealInputDerivatives",
        "fmi2GetRealOutputDerivatives",
        "fmi2DoStep",
        "fmi2CancelStep",
        "fmi2GetStatus",
        "fmi2GetRealStatus",
        "fmi2GetIntegerStatus",
        "fmi2GetBooleanStatus",
        "fmi2GetStringStatus",
    }
)

#: What a linux64 binary may link against: glibc's own libraries only.
LINUX_LIBS = frozenset(
    {
        "libc.so.6",
        "libm.so.6",
        "libdl.so.2",
        "libpthread.so.0",
        "librt.so.1",
        "libutil.so.1",
        "ld-linux-x86-64.so.2",
        "libgcc_s.so.1",
    }
)
#: What a win64 binary may import: DLLs of every Windows 10 (lower case).
WINDOWS_DLLS = frozenset(
    {
        "kernel32.dll",
        "ntdll.dll",
        "msvcrt.dll",
        "userenv.dll",
        "ws2_32.dll",
        "advapi32.dll",
        "bcryptprimitives.dll",
        "api-ms-win-core-synch-l1-2-0.dll",
    }
)
GLIBC_MAX = (2, 17)
FMU_MAX_BYTES = 1_000_000
SSP_MAX_BYTES = 2_000_000


def unavailable(what: str):
    """Fail (under run-tests) or skip (plain pytest) because ``what`` is missing."""
    message = f"{what} (scripts/setup installs it; ./build-fmu builds the FMUs)"
    if REQUIRED:
        pytest.fail(message)
    pytest.skip(message)


def tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        unavailable(f"{name} not found")
    return path


def run(args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in args], check=True, capture_output=True, text=True, **kw)


def fmu_path(model: str) -> Path:
    path = DIST / f"{model}.fmu"
    if not path.exists():
        unavailable(f"{path} missing")
    return path


@pytest.fixture(scope="session")
def extracted(tmp_path_factory):
    """model -> folder with the unzipped FMU."""
    root = tmp_path_factory.mktemp("fmus")
    out = {}
    for model in MODELS:
        with zipfile.ZipFile(fmu_path(model)) as z:
            z.extractall(root / model)
        out[model] = root / model
    return out


def binary(extracted, model: str, platform: str) -> Path:
    ext = {"linux64": "so", "win64": "dll"}[platform]
    return extracted[model] / "binaries" / platform / f"{model}.{ext}"


# ---- what the FMUs carry ----------------------------------------------------------------


@pytest.mark.parametrize("model", MODELS)
def test_fmu_carries_win64_and_linux64_and_is_small(model):
    path = fmu_path(model)
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
    assert names == [
        "modelDescription.xml",
        f"binaries/linux64/{model}.so",
        f"binaries/win64/{model}.dll",
        "documentation/index.html",
        "documentation/interface.md",
        "documentation/simulink.md",
        "documentation/modelica.md",
    ]
    size = path.stat().st_size
    assert size <= FMU_MAX_BYTES, f"{path.name} is {size} bytes (at most {FMU_MAX_BYTES})"


def test_ssp_carries_both_fmus_with_both_platforms_and_is_small():
    path = DIST / "WebTensionSystem.ssp"
    if not path.exists():
        unavailable(f"{path} missing")
    size = path.stat().st_size
    assert size <= SSP_MAX_BYTES, f"{path.name} is {size} bytes (at most {SSP_MAX_BYTES})"
    with zipfile.ZipFile(path) as ssp:
        for model in MODELS:
            with ssp.open(f"resources/{model}.fmu") as inner, zipfile.ZipFile(inner) as fmu:
                names = set(fmu.namelist())
            assert {f"binaries/linux64/{model}.so", f"binaries/win64/{model}.dll"} <= names


# ---- what the binaries export and need --------------------------------------------------


def linux_exports(path: Path) -> set[str]:
    out = run([tool("nm"), "-D", "--defined-only", path]).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


def windows_exports(path: Path) -> set[str]:
    out = run([tool("x86_64-w64-mingw32-objdump"), "-p", path]).stdout
    table = out.split("[Ordinal/Name Pointer] Table", 1)
    assert len(table) == 2, f"{path.name} has no export table"
    names = set()
    for line in table[1].splitlines()[1:]:
        m = re.match(r"\s*\[\s*\d+\]\s+(\S+)", line)
        if not m:
            break
        names.add(m.group(1))
    return names


def windows_imports(path: Path) -> set[str]:
    out = run([tool("x86_64-w64-mingw32-objdump"), "-p", path]).stdout
    return {m.lower() for m in re.findall(r"DLL Name:\s*(\S+)", out)}


@pytest.mark.parametrize("platform", ("linux64", "win64"))
@pytest.mark.parametrize("model", MODELS)
def test_binary_exports_only_the_fmi2_functions(extracted, model, platform):
    path = binary(extracted, model, platform)
    names = linux_exports(path) if platform == "linux64" else windows_exports(path)
    foreign = sorted(n for n in names if not n.startswith("fmi2"))
    assert not foreign, f"{platform}/{path.name} exports non-FMI symbols: {foreign}"
    assert names == FMI2_FUNCTIONS, (
        f"{platform}/{path.name}: missing {sorted(FMI2_FUNCTIONS - names)}, extra {sorted(names - FMI2_FUNCTIONS)}"
    )


def test_export_lists_of_the_linker_name_the_fmi2_functions():
    here = REPO / "fmus" / "exports"
    version_script = set(re.findall(r"^\s*(fmi2\w+);", (here / "fmi2.map").read_text(), re.MULTILINE))
    deffile = set(re.findall(r"^\s+(fmi2\w+)\s*$", (here / "fmi2.def").read_text(), re.MULTILINE))
    assert version_script == FMI2_FUNCTIONS
    assert deffile == FMI2_FUNCTIONS


def glibc_versions(path: Path) -> list[tuple[int, ...]]:
    out = run([tool("objdump"), "-T", path]).stdout
    return sorted({tuple(int(x) for x in v.split(".")) for v in re.findall(r"\bGLIBC_([0-9.]+)\b", out)})


@pytest.mark.parametrize("model", MODELS)
def test_linux64_runs_on_glibc_2_17(extracted, model):
    path = binary(extracted, model, "linux64")
    versions = glibc_versions(path)
    assert versions, f"{path.name}: no GLIBC symbol versions found (objdump -T)"
    newest = versions[-1]
    assert newest[:2] <= GLIBC_MAX, f"{path.name} needs GLIBC_{'.'.join(map(str, newest))} > 2.17"
    needed = set(re.findall(r"NEEDED\s+(\S+)", run([tool("objdump"), "-p", path]).stdout))
    assert needed <= LINUX_LIBS, f"{path.name} needs {sorted(needed - LINUX_LIBS)}"


@pytest.mark.parametrize("model", MODELS)
def test_win64_imports_only_windows_system_dlls(extracted, model):
    path = binary(extracted, model, "win64")
    imports = windows_imports(path)
    assert "kernel32.dll" in imports
    assert imports <= WINDOWS_DLLS, f"{path.name} imports {sorted(imports - WINDOWS_DLLS)}"


# ---- one description, a reproducible date -----------------------------------------------


def build_epoch() -> int:
    """The SOURCE_DATE_EPOCH build-fmu used: the environment's, else the commit time."""
    if os.environ.get("SOURCE_DATE_EPOCH"):
        return int(os.environ["SOURCE_DATE_EPOCH"])
    try:
        out = run(["git", "-C", REPO, "log", "-1", "--format=%ct"]).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout and no SOURCE_DATE_EPOCH: the build date is unknown")
    return int(out)


@pytest.mark.parametrize("model", MODELS)
def test_description_is_dated_and_zip_entries_are_fixed(model):
    epoch = build_epoch()
    t = time.gmtime(epoch)
    with zipfile.ZipFile(fmu_path(model)) as z:
        xml = z.read("modelDescription.xml").decode()
        infos = z.infolist()
    date = time.strftime("%Y-%m-%dT%H:%M:%SZ", t)
    assert f'generationDateAndTime="{date}"' in xml, (
        f"{model}.fmu is not dated {date} (SOURCE_DATE_EPOCH or the commit time): dist/ is from another "
        "commit, rerun ./build-fmu"
    )
    assert xml.count("guid=") == 1
    dos_time = (t.tm_year, t.tm_mon, t.tm_mday, t.tm_hour, t.tm_min, t.tm_sec // 2 * 2)
    for info in infos:
        assert info.date_time == dos_time, f"{info.filename}: {info.date_time}"
        assert info.compress_type == zipfile.ZIP_DEFLATED
        mode = info.external_attr >> 16 & 0o777
        assert mode == (0o755 if info.filename.startswith("binaries/") else 0o644), f"{info.filename}: {mode:o}"


# ---- the win64 binaries under wine against the linux64 ones ------------------------------


@pytest.fixture(scope="session")
def hosts(tmp_path_factory):
    """(linux host, windows host) executables of tests/platforms/fmu_host.c; the Windows one
    with the ProcessPrng shim (bcryptprimitives.dll) next to it."""
    src = REPO / "tests" / "platforms"
    out = tmp_path_factory.mktemp("host")
    flags = ["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror"]
    linux = out / "fmu_host"
    run([tool("gcc"), *flags, "-o", linux, src / "fmu_host.c", "-ldl", "-lm"])
    mingw = tool("x86_64-w64-mingw32-gcc")
    windows = out / "fmu_host.exe"
    run([mingw, *flags, "-o", windows, src / "fmu_host.c"])
    run([mingw, *flags, "-shared", "-o", out / "bcryptprimitives.dll", src / "processprng_shim.c", "-ladvapi32"])
    return linux, windows


@pytest.fixture(scope="session")
def wine(tmp_path_factory):
    """The command and environment that run a Windows program under wine, in a new prefix."""
    exe = shutil.which("wine64") or ("/usr/lib/wine/wine64" if Path("/usr/lib/wine/wine64").exists() else None)
    exe = exe or tool("wine")
    env = dict(
        os.environ,
        WINEPREFIX=str(tmp_path_factory.mktemp("wineprefix")),
        WINEDEBUG="-all",
        WINEDLLOVERRIDES="mscoree,mshtml=",
    )  # no Mono or Gecko installer
    yield exe, env
    server = shutil.which("wineserver") or "/usr/lib/wine/wineserver64"
    if Path(server).exists():
        subprocess.run([server, "-k"], env=env, check=False, capture_output=True)


def winpath(path: Path) -> str:
    """A Linux path as wine's Z: drive sees it."""
    return "Z:" + str(path.resolve()).replace("/", "\\")


def read_csv(path: Path) -> list[tuple[float, float]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["time", "tension"]
    return [(float(t), float(x)) for t, x in rows[1:]]


STOP, STEP = 10.0, 1e-3


@pytest.fixture(scope="session")
def startup_runs(hosts, wine, extracted, tmp_path_factory):
    """The Case 4 start-up, 10 s at 1 ms, by the C host: (linux64 rows, win64 rows, files)."""
    linux, windows = hosts
    out = tmp_path_factory.mktemp("runs")
    plant, controller = extracted["WebPlant"], extracted["TensionController"]
    run([linux, "cosim", plant, controller, STOP, STEP, out / "linux64.csv"])
    exe, env = wine
    run(
        [exe, windows, "cosim", winpath(plant), winpath(controller), STOP, STEP, winpath(out / "win64.csv")],
        env=env,
        cwd=windows.parent,
        timeout=600,
    )
    return read_csv(out / "linux64.csv"), read_csv(out / "win64.csv"), (out / "linux64.csv", out / "win64.csv")


def test_win64_under_wine_equals_linux64_at_every_point(startup_runs):
    lin, win, _ = startup_runs
    n = round(STOP / STEP) + 1
    assert len(lin) == len(win) == n
    assert [t for t, _ in lin] == [t for t, _ in win]
    worst = max(range(n), key=lambda i: abs(lin[i][1] - win[i][1]))
    diff = abs(lin[worst][1] - win[worst][1])
    assert diff <= 1e-9, f"win64 and linux64 differ by {diff} N at t = {lin[worst][0]} s"


def test_startup_tension_is_the_papers_on_both_platforms(startup_runs):
    lin, win, _ = startup_runs
    i = round(9.9 / STEP)
    for name, rows in (("linux64", lin), ("win64", win)):
        assert abs(rows[i][0] - 9.9) < 1e-9
        kgf = rows[i][1] / G
        assert abs(kgf - 0.509) <= 0.01, f"{name}: tension at 9.9 s is {kgf:.4f} kgf, expected 0.509 (docs/model.md §5)"
        assert abs(rows[0][1] / G - 0.5) < 1e-6, f"{name}: t(0) = {rows[0][1]} N, expected 0.5 kgf"


# ---- a whole life cycle under valgrind ------------------------------------------------------


def test_life_cycle_under_valgrind_has_no_memory_error_or_leak(hosts, extracted):
    """The C host's lifecycle mode drives both linux64 binaries through instantiate (and two
    refused instantiations), initialization, 1000 coupled steps, FMU states got, set,
    serialized, deserialized and freed (and foreign or corrupt ones refused), the error paths,
    reset and a second run, terminate and free: every status as FMI 2.0 says, and memcheck finds
    no invalid access and no lost block (valgrind --error-exitcode=1)."""
    linux, _ = hosts
    cmd = [
        tool("valgrind"),
        "--error-exitcode=1",
        "--leak-check=full",
        "--errors-for-leak-kinds=definite,indirect",
        "--show-leak-kinds=definite,indirect",
        linux,
        "lifecycle",
        extracted["WebPlant"],
        extracted["TensionController"],
    ]
    p = subprocess.run([str(a) for a in cmd], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr[-4000:]
    assert "lifecycle: ok" in p.stdout
    assert "ERROR SUMMARY: 0 errors" in p.stderr
    assert "definitely lost: 0 bytes" in p.stderr or "no leaks are possible" in p.stderr
    # the refused calls were told to the host's logger, each naming why
    for reason in (
        "does not match",
        "fmi2CoSimulation",
        "unknown value reference",
        "not a finite number",
        "another FMU",
        "checksum",
        "not allowed in state Terminated",
    ):
        assert reason in p.stderr, reason


# ---- reproducibility ----------------------------------------------------------------------


def test_build_is_reproducible_in_another_folder(tmp_path):
    """./build-fmu on a copy of this source tree, in another folder with a cold target dir,
    writes FMUs and an SSP byte-identical to dist/ (no absolute path, date or zip metadata
    differs)."""
    if not (REQUIRED or os.environ.get("WEBTENSION_TEST_REPRODUCIBLE") == "1"):
        pytest.skip(
            "rebuilds everything (minutes): runs under scripts/run-tests or with WEBTENSION_TEST_REPRODUCIBLE=1"
        )
    originals = {m: fmu_path(m).read_bytes() for m in MODELS}
    ssp = (DIST / "WebTensionSystem.ssp").read_bytes()
    packager = REPO / "target" / "release" / "webtension"
    if not packager.exists():
        unavailable(f"{packager} missing")
    files = run(["git", "-C", REPO, "ls-files", "-z", "--cached", "--others", "--exclude-standard"]).stdout
    copy = tmp_path / "elsewhere" / "webtension"
    for name in filter(None, files.split("\0")):
        src = REPO / name
        if src.is_file():
            (copy / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, copy / name)
    (copy / ".venv").symlink_to(REPO / ".venv")
    # The same source, date and packager (host code, not part of the binaries); build-fmu's
    # cross build starts from nothing in the new folder.
    with zipfile.ZipFile(fmu_path(MODELS[0])) as z:
        date = re.search(r'generationDateAndTime="([^"]+)"', z.read("modelDescription.xml").decode()).group(1)
    epoch = calendar.timegm(time.strptime(date, "%Y-%m-%dT%H:%M:%SZ"))  # the date dist/ was built with
    env = dict(os.environ, WEBTENSION_SKIP_SETUP="1", SOURCE_DATE_EPOCH=str(epoch), WEBTENSION_PACKAGER=str(packager))
    subprocess.run([copy / "build-fmu"], cwd=copy, env=env, check=True)
    for model in MODELS:
        rebuilt = (copy / "dist" / f"{model}.fmu").read_bytes()
        if rebuilt != originals[model]:
            with zipfile.ZipFile(fmu_path(model)) as a, zipfile.ZipFile(copy / "dist" / f"{model}.fmu") as b:
                differ = [n for n in a.namelist() if a.read(n) != b.read(n)]
            pytest.fail(f"{model}.fmu differs when built in {copy}: entries {differ}")
    assert (copy / "dist" / "WebTensionSystem.ssp").read_bytes() == ssp, "the SSP differs when built elsewhere"
