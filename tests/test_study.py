"""`hybridnest study`: a seconds-long SQLite study, and a study shared by two processes through a
real local PostgreSQL server (skipped, with the reason, where none can be started)."""

import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile

import pytest

from conftest import EXAMPLES
from search.config import SearchConfig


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
    assert 40 <= cfg.episode_moves <= 400
    # the written file is a --config for solve
    s = subprocess.run([sys.executable, "-m", "hybridnest", "solve", str(EXAMPLES / "rot90.json"), "--moves", "20",
                        "--workers", "1", "--config", str(tmp_path / "best.json"), "--out", str(tmp_path / "s.json"),
                        "--quiet"], capture_output=True, text=True)
    assert s.returncode == 0, s.stderr


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def postgres():
    initdb, pg_ctl = shutil.which("initdb"), shutil.which("pg_ctl")
    if not initdb or not pg_ctl:
        pytest.skip("no PostgreSQL server binaries (initdb, pg_ctl) on this machine")
    pytest.importorskip("psycopg2", reason="psycopg2 is not installed")
    prefix = []
    if os.geteuid() == 0:   # PostgreSQL refuses to run as root
        if subprocess.run(["id", "postgres"], capture_output=True).returncode != 0:
            pytest.skip("running as root and there is no 'postgres' user to run the server")
        prefix = ["su", "postgres", "-s", "/bin/sh", "-c"]
    root = tempfile.mkdtemp(prefix="hybridnest-pg-")   # outside pytest's root-only tmp tree
    data = os.path.join(root, "data")
    os.mkdir(data)
    if prefix:
        shutil.chown(root, "postgres")
        shutil.chown(data, "postgres")
    port = _free_port()

    def run(cmd: str):
        return subprocess.run(prefix + [cmd] if prefix else ["/bin/sh", "-c", cmd], capture_output=True, text=True)

    r = run(f"{initdb} -D {data} -A trust -U postgres")
    if r.returncode != 0:
        pytest.skip(f"initdb failed: {r.stderr.strip()[:200]}")
    r = run(f"{pg_ctl} -D {data} -w -l {data}/log -o '-p {port} -k {data} -c listen_addresses=127.0.0.1' start")
    if r.returncode != 0:
        pytest.skip(f"the PostgreSQL server did not start: {r.stderr.strip()[:200]}")
    try:
        import psycopg2

        conn = psycopg2.connect(host="127.0.0.1", port=port, user="postgres", dbname="postgres")
        conn.autocommit = True
        conn.cursor().execute("CREATE DATABASE studies")
        conn.close()
        yield f"postgresql+psycopg2://postgres@127.0.0.1:{port}/studies"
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
