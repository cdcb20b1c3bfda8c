"""`hybridnest study`: a seconds-long SQLite study, and a study shared by two processes through a
real PostgreSQL server the test starts itself (skipped, with the reason, where a developer has
none; never in CI)."""

import glob
import json
import os
import shutil
import subprocess
import sys
import tempfile

import pytest

from conftest import EXAMPLES
from hybridnest.search.config import SearchConfig


def study(*args, cwd):
    return subprocess.Popen([sys.executable, "-m", "hybridnest", "study", str(EXAMPLES / "rot90.json"),
                             "--budget", "1s", "--workers", "1", *args], cwd=cwd, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def test_sqlite_study_writes_a_usable_config(tmp_path):
    p = study("--trials", "3", "--out", str(tmp_path / "best.json"), cwd=tmp_path)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert (tmp_path / "best.db").exists() and "best trial" in out
    cfg = SearchConfig.from_dict(json.loads((tmp_path / "best.json").read_text()))
    assert 40 <= cfg.episode_patience <= 400
    # the written file is a --config for solve
    s = subprocess.run([sys.executable, "-m", "hybridnest", "solve", str(EXAMPLES / "rot90.json"), "--moves", "20",
                        "--workers", "1", "--config", str(tmp_path / "best.json"), "--out", str(tmp_path / "s.json"),
                        "--quiet"], capture_output=True, text=True)
    assert s.returncode == 0, s.stderr


def _server_binaries() -> tuple[str, str] | None:
    """initdb and pg_ctl: on the PATH, or where Debian's postgresql package puts them."""
    found = [shutil.which(name) for name in ("initdb", "pg_ctl")]
    if all(found):
        return found[0], found[1]
    for bindir in sorted(glob.glob("/usr/lib/postgresql/*/bin"), reverse=True):
        if all(os.access(os.path.join(bindir, n), os.X_OK) for n in ("initdb", "pg_ctl")):
            return os.path.join(bindir, "initdb"), os.path.join(bindir, "pg_ctl")
    return None


def _unavailable(reason: str):
    """Skipped where a developer has no server; CI installs one (.ci/run), so there it fails."""
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI must run the PostgreSQL study test: {reason}")
    pytest.skip(reason)


@pytest.fixture
def postgres():
    """A real PostgreSQL server of its own: initdb in a temporary directory, a unix socket in it
    (no TCP), stopped and removed at the end. Yields the optuna storage URL of a fresh database."""
    binaries = _server_binaries()
    if binaries is None:
        _unavailable("no PostgreSQL server binaries (initdb, pg_ctl; Debian's postgresql package)")
    initdb, pg_ctl = binaries
    pytest.importorskip("psycopg2", reason="psycopg2 is not installed")
    prefix = []
    if os.geteuid() == 0:   # PostgreSQL refuses to run as root
        if subprocess.run(["id", "postgres"], capture_output=True).returncode != 0:
            _unavailable("running as root and there is no 'postgres' user to run the server")
        prefix = ["su", "postgres", "-s", "/bin/sh", "-c"]
    root = tempfile.mkdtemp(prefix="hn-pg-")   # short: a socket path has at most 107 bytes
    data = os.path.join(root, "data")
    os.mkdir(data)
    if prefix:
        shutil.chown(root, "postgres")
        shutil.chown(data, "postgres")
    port = "5433"   # names the socket file (.s.PGSQL.5433) in our own directory; no TCP is opened

    def run(cmd: str):
        return subprocess.run(prefix + [cmd] if prefix else ["/bin/sh", "-c", cmd], capture_output=True, text=True)

    r = run(f"{initdb} -D {data} -A trust -U postgres")
    if r.returncode != 0:
        _unavailable(f"initdb failed: {r.stderr.strip()[:200]}")
    r = run(f"{pg_ctl} -D {data} -w -l {data}/log -o \"-p {port} -k {root} -c listen_addresses=''\" start")
    if r.returncode != 0:
        _unavailable(f"the PostgreSQL server did not start: {r.stderr.strip()[:200]}")
    try:
        import psycopg2

        conn = psycopg2.connect(host=root, port=port, user="postgres", dbname="postgres")
        conn.autocommit = True
        conn.cursor().execute("CREATE DATABASE studies")
        conn.close()
        yield f"postgresql+psycopg2://postgres@/studies?host={root}&port={port}"
    finally:
        run(f"{pg_ctl} -D {data} -m fast stop")
        shutil.rmtree(root, ignore_errors=True)


def test_study_shared_by_two_processes_through_postgresql(postgres, tmp_path):
    procs = [study("--trials", "2", "--storage", postgres, "--study-name", "shared", "--seed", str(k),
                   "--out", str(tmp_path / f"best{k}.json"), cwd=tmp_path) for k in range(2)]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    import optuna

    s = optuna.load_study(study_name="shared", storage=postgres)
    assert len([t for t in s.trials if t.state.is_finished()]) == 4
