"""The flight-framework adapters (adapters/fprime, adapters/cfs), checked with the
frameworks' own tools.

Always: the FPP types generated from the interface declaration pass `fpp-check` (the FPP
compiler F´ v3.5.0 uses, from PyPI), and every FPP file of the F´ adapter parses
(`fpp-syntax`).

With F´ v3.5.0's source (`SPACEHIL_FPRIME_PATH`, or `adapters/fprime/lib/fprime`) and
`fprime-util` (PATH, or `SPACEHIL_FPRIME_UTIL`): the sample deployment is built in a copy of
the adapter with the SDK linked shared, passes `spacehil conformance` 15 of 15 (its JUnit
read with junitparser) and flies the shipped default scenario to the same stream digest as
the C example with the same law; linked statically it flies it too.

With a cFS bundle (`SPACEHIL_CFS_PATH`: cFS v7.0.0 with its cfe, osal, psp and tools): the
mission of adapters/cfs is built and passes conformance 15 of 15 and flies to that digest.

The sources come from the frameworks' public repositories, which a CI machine without that
network cannot fetch: those tests are then skipped, saying so (`pytest -rs`).
"""

import json
import os
import re
import shutil
import subprocess
import tempfile

import pytest
from junitparser import JUnitXml

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.environ.get("SPACEHIL_BIN", os.path.join(ROOT, "target", "release", "spacehil"))
ADAPTER = os.path.join(ROOT, "adapters", "fprime")
SCENARIO = os.path.join(ROOT, "config", "scenarios", "motion_sync.toml")
VENV_BIN = os.path.join(ROOT, ".venv", "bin")


def fpp_tool(name):
    path = shutil.which(name) or os.path.join(VENV_BIN, name)
    assert os.access(path, os.X_OK), (
        f"{name} not found: it comes with scripts/requirements.txt "
        "(.venv/bin/pip install -r scripts/requirements.txt)"
    )
    return path


def fpp_files():
    found = []
    for folder, dirs, files in os.walk(ADAPTER):
        dirs[:] = [d for d in dirs if d != "lib" and not d.startswith("build-")]
        found += [os.path.join(folder, f) for f in files if f.endswith(".fpp")]
    return sorted(found)


def run(cmd, **kw):
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=1200, **kw)
    return out


def test_the_generated_fpp_types_pass_fpp_check():
    types = os.path.join(ADAPTER, "Spacehil", "Types", "SpacehilTypes.fpp")
    out = run([fpp_tool("fpp-check"), types])
    assert out.returncode == 0, out.stdout + out.stderr


def test_every_fpp_file_of_the_adapter_parses():
    files = fpp_files()
    assert len(files) == 5, files
    for f in files:
        out = run([fpp_tool("fpp-syntax"), f])
        assert out.returncode == 0, f"{f}: {out.stdout}{out.stderr}"


def fprime_source():
    """F´ v3.5.0's source folder, or the reason there is none."""
    path = os.environ.get("SPACEHIL_FPRIME_PATH") or os.path.join(ADAPTER, "lib", "fprime")
    if not os.path.isfile(os.path.join(path, "cmake", "FPrime.cmake")):
        return None, (
            f"F´ v3.5.0 source not found at {path} (set SPACEHIL_FPRIME_PATH to a checkout of "
            "https://github.com/nasa/fprime at v3.5.0; the tests do not fetch it)"
        )
    return path, None


def fprime_util():
    path = os.environ.get("SPACEHIL_FPRIME_UTIL") or shutil.which("fprime-util")
    if not path:
        return None, (
            "fprime-util not found (pip install -r adapters/fprime/requirements.txt, "
            "or set SPACEHIL_FPRIME_UTIL)"
        )
    return path, None


def build_deployment(work, fprime, util, sdk, static):
    """Builds the sample deployment in a copy of the adapter under `work`; its binary."""
    copy = os.path.join(work, "fprime")
    shutil.copytree(
        ADAPTER, copy, ignore=shutil.ignore_patterns("lib", "build-fprime-*", "build-artifacts")
    )
    os.makedirs(os.path.join(copy, "lib"))
    os.symlink(os.path.abspath(fprime), os.path.join(copy, "lib", "fprime"))
    deployment = os.path.join(copy, "SpacehilDeployment")
    # F´'s CMake finds the fpp tools on PATH, beside fprime-util.
    env = dict(os.environ, PATH=os.path.dirname(util) + os.pathsep + os.environ["PATH"])
    flags = [f"-DCMAKE_PREFIX_PATH={sdk}", f"-DSPACEHIL_FSW_STATIC={'ON' if static else 'OFF'}"]
    for step in ([util, "generate", *flags], [util, "build", "-j2"]):
        out = run(step, cwd=deployment, env=env)
        assert out.returncode == 0, f"{' '.join(step)}: {out.stdout[-4000:]}{out.stderr[-4000:]}"
    binary = os.path.join(
        deployment, "build-artifacts", "Linux", "SpacehilDeployment", "bin", "SpacehilDeployment"
    )
    assert os.access(binary, os.X_OK), binary
    return binary


def install_sdk(work):
    sdk = os.path.join(work, "sdk")
    out = run(["bash", os.path.join(ROOT, "scripts", "install_sdk.sh"), sdk, "--no-build"])
    assert out.returncode == 0, out.stdout + out.stderr
    return sdk


def passes_conformance(gnc_cmd, work):
    """`spacehil conformance` of `gnc_cmd`: 15 test cases in its JUnit file, all passed."""
    junit = os.path.join(work, "conformance.xml")
    out = run([BIN, "conformance", "--gnc-cmd", gnc_cmd, "--junit", junit, "--force"])
    assert out.returncode == 0, out.stdout + out.stderr
    cases = [case for suite in JUnitXml.fromfile(junit) for case in suite]
    assert len(cases) == 15, [c.name for c in cases]
    assert all(c.is_passed for c in cases), [(c.name, c.result) for c in cases if not c.is_passed]


def flies(gnc_cmd, console):
    """Runs the default scenario with `gnc_cmd`; its stream digest."""
    out = run([BIN, "run", SCENARIO, "--gnc-cmd", gnc_cmd, "--gnc-output", console, "--force"])
    assert out.returncode == 0, out.stdout + out.stderr
    assert ": completed" in out.stdout, out.stdout
    return re.search(r"stream digest ([0-9a-f]{16})", out.stdout).group(1)


def c_example_digest(work, sdk):
    """The stream digest of examples/c/pd_hold.c (the same joint-hold law) on the scenario."""
    binary = os.path.join(work, "pd_hold")
    pc = dict(os.environ, PKG_CONFIG_PATH=os.path.join(sdk, "lib", "pkgconfig"))
    flags = run(["pkg-config", "--cflags", "--libs", "spacehil_fsw"], env=pc).stdout.split()
    source = os.path.join(ROOT, "examples", "c", "pd_hold.c")
    out = run(["cc", "-std=c11", source, *flags, "-o", binary])
    assert out.returncode == 0, out.stderr
    return flies(binary, os.path.join(work, "pd_hold.gnc.txt"))


def test_the_fprime_deployment_builds_and_passes_conformance():
    fprime, why = fprime_source()
    if why:
        pytest.skip(why)
    util, why = fprime_util()
    if why:
        pytest.skip(why)
    work = tempfile.mkdtemp(prefix="spacehil-fprime-")
    sdk = install_sdk(work)

    shared = build_deployment(os.path.join(work, "shared"), fprime, util, sdk, static=False)
    # F´'s own dictionary of the deployment (what its ground system reads) has the link's
    # telemetry channels and events.
    dictionary = os.path.join(
        os.path.dirname(os.path.dirname(shared)), "dict", "SpacehilDeploymentTopologyDictionary.json"
    )
    with open(dictionary, encoding="utf-8") as f:
        d = json.load(f)
    link = "SpacehilDeployment.spacehilLink."
    channels = {c["name"] for c in d["telemetryChannels"] if c["name"].startswith(link)}
    events = {e["name"] for e in d["events"] if e["name"].startswith(link)}
    assert channels == {link + n for n in ["Tick", "ResponseTime", "ResponseTimeMax", "CommandsSent"]}
    assert events == {
        link + n for n in ["RunJoined", "RunEnded", "LinkFailed", "NoCommand", "ResponseSummary"]
    }
    passes_conformance(shared, work)
    digest = flies(shared, os.path.join(work, "shared.gnc.txt"))
    # The FPP structs and their copies carry every value: the same law flies the same run.
    assert digest == c_example_digest(work, sdk)

    static = build_deployment(os.path.join(work, "static"), fprime, util, sdk, static=True)
    ldd = run(["ldd", static])
    assert "libspacehil_fsw" not in ldd.stdout, ldd.stdout
    console = os.path.join(work, "static.gnc.txt")
    assert flies(static, console) == digest
    # The link's events, printed by F´'s text logger, are the flight software's console.
    with open(console, encoding="utf-8") as f:
        text = f.read()
    assert "RunJoined" in text and "RunEnded : the run ended: COMPLETED" in text, text
    assert "SpacehilDeployment: the run completed" in text, text


def cfs_bundle():
    """A cFS bundle's folder, or the reason there is none."""
    path = os.environ.get("SPACEHIL_CFS_PATH", "")
    needed = ["cfe/CMakeLists.txt", "osal/CMakeLists.txt", "psp/CMakeLists.txt", "tools/CMakeLists.txt"]
    missing = [n for n in needed if not os.path.isfile(os.path.join(path, n))]
    if not path or missing:
        return None, (
            f"no cFS bundle at SPACEHIL_CFS_PATH={path!r} (missing {', '.join(missing)}): set it "
            "to a clone of https://github.com/nasa/cFS at v7.0.0 with its submodules; the tests "
            "do not fetch it"
        )
    with open("/proc/sys/fs/mqueue/msg_max") as f:
        if int(f.read()) < 64:
            return None, "cFE needs message queues of depth 64: sysctl fs.mqueue.msg_max=64"
    return path, None


def test_the_cfs_mission_builds_and_passes_conformance():
    bundle, why = cfs_bundle()
    if why:
        pytest.skip(why)
    work = tempfile.mkdtemp(prefix="spacehil-cfs-")
    sdk = install_sdk(work)
    defs = os.path.join(work, "spacehil_defs")
    shutil.copytree(os.path.join(bundle, "cfe", "cmake", "sample_defs"), defs)
    for f in os.listdir(os.path.join(ROOT, "adapters", "cfs", "mission")):
        shutil.copy(os.path.join(ROOT, "adapters", "cfs", "mission", f), defs)
    build = os.path.join(work, "build")
    os.makedirs(build)
    env = dict(
        os.environ, CFS_APP_PATH=os.path.join(ROOT, "adapters", "cfs"), CMAKE_PREFIX_PATH=sdk
    )
    for step in (
        [
            "cmake", "-DSIMULATION=native", "-DMISSIONCONFIG=spacehil", f"-DMISSION_DEFS={defs}",
            "-DCMAKE_INSTALL_PREFIX=/exe", os.path.join(bundle, "cfe"),
        ],
        ["make", "-j2", "mission-all"],
        ["make", f"DESTDIR={build}", "mission-install"],
    ):
        out = run(step, cwd=build, env=env)
        assert out.returncode == 0, f"{' '.join(step)}: {out.stdout[-4000:]}{out.stderr[-4000:]}"
    cpu1 = os.path.join(build, "exe", "cpu1")
    assert os.path.isfile(os.path.join(cpu1, "cf", "spacehil_link.so"))
    gnc_cmd = f"cd {cpu1} && exec ./core-cpu1"
    passes_conformance(gnc_cmd, work)
    console = os.path.join(work, "cfs.gnc.txt")
    assert flies(gnc_cmd, console) == c_example_digest(work, sdk)
    with open(console, encoding="utf-8") as f:
        text = f.read()
    assert "SPACEHIL_LINK 1: spacehil_link: joined run" in text, text
    assert "spacehil_link: the run completed" in text, text
