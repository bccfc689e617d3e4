"""The container and cluster files of deploy/, checked without a Docker engine
(none runs on the project's machines): they parse, they name files and
flags that exist, and the runtime image installs every shared library the
binaries it copies load."""
import re
import shlex
import subprocess
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
DEPLOY = ROOT / "deploy"
SERVER = ROOT / "build" / "server" / "slidewave-server"
RUN = ROOT / "build" / "server" / "slidewave-run"


def dockerfile_stages() -> list[dict]:
    """Each stage of deploy/Dockerfile: its FROM line and its instructions,
    continuation lines joined, comments dropped."""
    text = re.sub(r"\\\n", " ", (DEPLOY / "Dockerfile").read_text())
    stages = []
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        word, _, rest = line.partition(" ")
        if word == "FROM":
            stages.append({"from": rest, "lines": []})
        else:
            stages[-1]["lines"].append((word, rest))
    return stages


def apt_packages(stage: dict) -> list[str]:
    pkgs = []
    for word, rest in stage["lines"]:
        if word == "RUN" and "apt-get install" in rest:
            cmd = rest.split("apt-get install", 1)[1].split("&&", 1)[0]
            pkgs += [w for w in shlex.split(cmd) if not w.startswith("-")]
    return pkgs


def server_flags() -> set[str]:
    if not SERVER.exists():
        pytest.fail("build/server/slidewave-server is missing: run scripts/setup")
    text = subprocess.run([SERVER, "--help"], capture_output=True, text=True).stdout
    return set(re.findall(r"--[a-z][a-z-]*", text))


def test_the_yaml_files_parse_and_name_the_image_and_port_the_dockerfile_gives():
    compose = yaml.safe_load((DEPLOY / "compose.yaml").read_text())
    service = compose["services"]["slidewave"]
    assert service["build"] == {"context": "..", "dockerfile": "deploy/Dockerfile"}
    assert (DEPLOY / service["build"]["context"] / service["build"]["dockerfile"]).exists()
    assert "127.0.0.1:50051:50051" in service["ports"]
    assert "slidewave-data:/var/lib/slidewave" in service["volumes"]
    docs = list(yaml.safe_load_all((DEPLOY / "kubernetes.yaml").read_text()))
    assert [d["kind"] for d in docs] == ["StatefulSet", "Service"]
    pod = docs[0]["spec"]["template"]["spec"]
    container = pod["containers"][0]
    assert docs[0]["spec"]["replicas"] == 1  # one SQLite job store
    assert container["readinessProbe"] == {"grpc": {"port": 50051}}  # grpc.health.v1
    assert {"name": "data", "mountPath": "/var/lib/slidewave"} in container["volumeMounts"]
    args = container["args"]
    assert args[args.index("--listen") + 1].endswith(":50051")
    assert args[args.index("--tokens") + 1].startswith("/etc/slidewave/")
    flags = server_flags()
    assert {a for a in args if a.startswith("--")} <= flags, args
    # The jobs' threads follow the CPU limit (a quota does not change the cores seen).
    env = {e["name"]: e for e in container["env"]}
    assert env["OMP_NUM_THREADS"]["valueFrom"]["resourceFieldRef"]["resource"] == "limits.cpu"
    assert str(service["cpus"]) == service["environment"]["OMP_NUM_THREADS"]


def test_the_dockerfile_builds_the_binaries_it_copies_and_runs_the_server_with_real_flags():
    build, runtime = dockerfile_stages()
    assert build["from"] == "debian:12 AS build" and runtime["from"] == "debian:12-slim"
    run = " ".join(rest for word, rest in build["lines"] if word == "RUN" and "cmake" in rest)
    targets = run.split("--target", 1)[1].split()
    assert targets == ["slidewave-server", "slidewave-run"]
    for option in re.findall(r"-D(SLIDEWAVE_[A-Z_]+)=", run):  # options CMakeLists.txt has
        assert f"option({option} " in (ROOT / "CMakeLists.txt").read_text(), option
    copied = [rest for word, rest in runtime["lines"] if word == "COPY"][0].split()
    assert copied[0] == "--from=build" and copied[-1] == "/usr/local/bin/"
    assert [Path(p).name for p in copied[1:-1]] == targets
    for p in copied[1:-1]:  # the same layout as a local build
        assert (ROOT / "build" / Path(p).relative_to("/src/build")).exists(), p
    entry = [rest for word, rest in runtime["lines"] if word == "ENTRYPOINT"][0]
    cmd = [rest for word, rest in runtime["lines"] if word == "CMD"][0]
    argv = yaml.safe_load(entry) + yaml.safe_load(cmd)  # JSON arrays
    assert argv[0] == "slidewave-server"
    assert {a for a in argv if a.startswith("--")} <= server_flags(), argv
    # git in the build stage and .git in the context: the image's binaries
    # record their commit; a local build/ kept out of the context (its
    # CMakeCache.txt names this checkout, and cmake refuses it at /src).
    assert "git" in apt_packages(build)
    ignored = [ln.strip() for ln in (ROOT / ".dockerignore").read_text().splitlines()
               if ln.strip() and not ln.startswith("#")]
    assert {"build/", ".venv/", "out/"} <= set(ignored) and ".git" not in " ".join(ignored)


def installed_packages() -> dict[str, list[str]]:
    """Every package installed here, with the names it depends on (Depends,
    Pre-Depends; each alternative), from one dpkg-query."""
    q = subprocess.run(["dpkg-query", "-W", "-f=${Package}|${Status}|${Depends}, ${Pre-Depends}\n"],
                       capture_output=True, text=True, check=True)
    out = {}
    for line in q.stdout.splitlines():
        name, status, deps = line.split("|", 2)
        if "install ok installed" not in status:
            continue
        out[name] = [alt.strip().split(" ")[0].split(":")[0]
                     for dep in deps.split(",") for alt in dep.split("|") if alt.strip()]
    return out


def installed_closure(packages: list[str], installed: dict[str, list[str]]) -> set[str]:
    """The packages and everything they depend on, as installed here: what
    apt-get install brings into the image."""
    seen, todo = set(), list(packages)
    while todo:
        p = todo.pop()
        if p in seen or p not in installed:
            continue
        seen.add(p)
        todo += installed[p]
    return seen


def test_the_runtime_image_installs_every_library_the_binaries_load():
    # Each shared library slidewave-server and slidewave-run load (ldd) comes
    # from a Debian package; that package must be one the runtime stage
    # installs or one they depend on, or part of debian:12-slim's C/C++ base.
    _, runtime = dockerfile_stages()
    listed = apt_packages(runtime)
    installed = installed_packages()
    for p in listed:  # each a real Debian 12 package, installed here
        assert p in installed, f"{p}: not a package installed here"
    have = installed_closure(listed, installed) | {"libc6", "libgcc-s1", "libstdc++6"}
    libs = set()
    for binary in (SERVER, RUN):
        out = subprocess.run(["ldd", binary], capture_output=True, text=True, check=True).stdout
        libs |= set(re.findall(r"=> (/\S+)", out))
    # One dpkg -S for every path, the library's and its target's (/lib is
    # /usr/lib on Debian 12, and the owner may list either).
    paths = sorted(libs | {str(Path(lib).resolve()) for lib in libs})
    q = subprocess.run(["dpkg", "-S", *paths], capture_output=True, text=True)
    owner_of = {}
    for line in q.stdout.splitlines():
        pkg, _, path = line.partition(": ")
        owner_of[path.strip()] = pkg.split(":")[0].split(",")[0]
    needed = {}
    for lib in libs:
        owner = owner_of.get(lib) or owner_of.get(str(Path(lib).resolve()))
        if owner is None:  # usrmerge: dpkg knows /lib/x86_64-linux-gnu/..., ldd says /usr/lib
            alt = lib.replace("/usr/lib/", "/lib/", 1)
            owner = subprocess.run(["dpkg", "-S", alt], capture_output=True,
                                   text=True).stdout.split(":", 1)[0] or None
        assert owner, f"a binary loads {lib}, which no Debian package owns"
        needed.setdefault(owner, lib)
    missing = {p: lib for p, lib in needed.items() if p not in have}
    assert not missing, f"the runtime stage does not install: {missing}"
    assert len(needed) > 10  # ldd was read (grpc, protobuf, hdf5, sqlite, ...)


def test_the_alerting_rules_parse_and_name_only_metrics_the_server_exports(tmp_path):
    # deploy/prometheus-rules.yaml: each rule has what Prometheus needs, and
    # every slidewave_* metric its expression names is in a running server's
    # /metrics (a renamed metric would leave an alert that never fires).
    import socket
    import urllib.request

    rules = yaml.safe_load((DEPLOY / "prometheus-rules.yaml").read_text())
    (group,) = rules["groups"]
    named = set()
    for r in group["rules"]:
        assert set(r) <= {"alert", "expr", "for", "labels", "annotations"}, r
        assert r["alert"].startswith("Slidewave") and r["expr"].strip(), r
        assert r["labels"]["severity"] in ("critical", "warning"), r
        assert r["annotations"]["summary"] and r["annotations"]["description"], r
        assert "for" not in r or re.fullmatch(r"\d+[smh]", r["for"]), r
        named |= set(re.findall(r"\bslidewave_[a-z_]+", r["expr"]))
    assert {"slidewave_waiting_for_room", "slidewave_jobs"} <= named
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    srv = subprocess.Popen([SERVER, "--listen", "127.0.0.1:0", "--metrics", f"127.0.0.1:{port}",
                            "--data", str(tmp_path / "data")], stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True)
    try:
        assert "listening on" in srv.stdout.readline()
        import time

        for _ in range(50):  # the job gauges come with the first refresh, within a second
            text = urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics",
                                          timeout=10).read().decode()
            if "slidewave_jobs{" in text:
                break
            time.sleep(0.1)
    finally:
        srv.terminate()
        srv.wait(timeout=60)
    exported = set(re.findall(r"^(slidewave_[a-z_]+)", text, re.M))
    assert named <= exported, named - exported
