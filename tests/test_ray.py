"""Sweeps on Ray (dsm_jax._analysis.distributed): a real local cluster on 127.0.0.1, two workers.

The reference is the local run of the same study: the Ray backend runs the same chunks
(the same batch composition, the last one padded the same way) through the same program,
so the tables must agree bit for bit. Workers are killed for real (`os._exit` in a task on
its first attempt) and Ray's retry must fill their cases in.
"""

import os
import warnings
from pathlib import Path

import numpy as np
import pytest

ray = pytest.importorskip(
    "ray", reason='the ray extra is not installed (pip install "dsm-jax[ray]"): Ray backend not tested'
)

import dsm_jax  # noqa: E402
from dsm_jax._analysis import distributed  # noqa: E402
from dsm_jax._cli.main import main  # noqa: E402
from tests.helpers import starved  # noqa: E402

EXAMPLE = Path(__file__).parents[1] / "examples" / "substitute_k6.toml"
VALUES = np.linspace(85.0, 150.0, 10)[:, None]  # 10 cases, chunk 4: three tasks, the last padded

STUDY = """
[sweep]
config = "{config}"
output = "sweep.csv"
threshold = "40 kN"
chunk = 4
[sweep.grid]
velocity = {{ start = "85 m/s", stop = "150 m/s", num = 5 }}
gamma = {{ values = ["60 deg", "90 deg"] }}
"""


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A local Ray instance bound to loopback with two worker CPUs, shared compilation cache."""
    cache = tmp_path_factory.mktemp("jax-cache")
    distributed.start_local(num_cpus=2, cache_dir=cache)  # ray.init(address="local", ...) on 127.0.0.1
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def scenario():
    return dsm_jax.load_config(EXAMPLE)


@pytest.fixture(scope="module")
def local(scenario):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return dsm_jax.evaluate_cases(scenario, ["velocity"], VALUES, chunk=4)


def test_cluster_is_on_loopback(cluster):
    assert [node["NodeManagerAddress"] for node in cluster.nodes()] == ["127.0.0.1"]
    assert cluster.cluster_resources()["CPU"] == 2


@pytest.mark.slow
def test_cli_sweep_on_ray_writes_the_local_csv(cluster, tmp_path, capsys):
    (tmp_path / "study.toml").write_text(STUDY.format(config=EXAMPLE.as_posix()))
    study = str(tmp_path / "study.toml")
    assert main(["sweep", study, "--output", str(tmp_path / "local.csv")]) == 0
    assert main(["sweep", study, "--output", str(tmp_path / "ray.csv"), "--ray"]) == 0
    assert (tmp_path / "ray.csv").read_bytes() == (tmp_path / "local.csv").read_bytes()
    assert "10 cases in" in capsys.readouterr().out


@pytest.mark.slow
def test_killed_worker_loses_no_case(cluster, scenario, local):
    def die_once(number, attempt):  # the worker process of task 1 dies on its first attempt
        if number == 1 and attempt == 1:
            os._exit(1)

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = distributed.evaluate_cases_ray(scenario, ["velocity"], VALUES, chunk=4, _hook=die_once)
    retried = [str(w.message) for w in caught if w.category is distributed.RetriedWarning]
    assert retried and "Ray task 1 (cases 4..7) ran 2 times" in retried[0]
    assert out.keys() == local.keys()
    for key in local:
        assert np.array_equal(out[key], local[key]), key


@pytest.mark.slow
def test_tasks_run_in_one_process_per_cpu(cluster, scenario, tmp_path):
    """A task that waited inside on another Ray call would hand its CPU to a new worker process,
    which imports dsm-jax and compiles again: a sweep must keep to the cluster's two workers."""
    log = tmp_path / "pids"

    def record(number, attempt):
        with open(log, "a") as f:
            f.write(f"{os.getpid()}\n")

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        distributed.evaluate_cases_ray(
            scenario, ["velocity"], np.repeat(VALUES, 2, axis=0), chunk=4, _hook=record
        )
    pids = log.read_text().split()
    assert len(pids) == 5 and len(set(pids)) <= 2


@pytest.mark.slow
def test_failed_task_reports_its_cases(cluster, scenario):
    def broken(number, attempt):
        if number == 2:
            raise RuntimeError("disk full")

    with pytest.raises(dsm_jax.SolveError) as err:
        distributed.evaluate_cases_ray(scenario, ["velocity"], VALUES, chunk=4, max_retries=1, _hook=broken)
    message = str(err.value)
    assert "2 of 10 cases have no result (1 of 3 Ray tasks failed)" in message
    assert "case 8 (velocity = 142.778 m/s); case 9 (velocity = 150 m/s)" in message
    assert "failed after 1 retries" in message and "disk full" in message


def test_refused_value_names_it_before_any_task(cluster, scenario):
    with pytest.raises(dsm_jax.ConfigError, match="velocity"):
        distributed.evaluate_cases_ray(scenario, ["velocity"], [[100.0], [-5.0]], chunk=4)


def test_backend_checked():
    with pytest.raises(dsm_jax.ConfigError, match="must be 'local' or 'ray'"):
        distributed.check_backend("dask")


def test_missing_ray_names_the_extra(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray":
            raise ImportError("no ray")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(dsm_jax.ConfigError, match=r'pip install "dsm-jax\[ray\]"'):
        distributed.import_ray()


@pytest.mark.slow
def test_npz_with_curves_and_global_sensitivity_on_ray(cluster, scenario, tmp_path):
    text = STUDY.format(config=EXAMPLE.as_posix()).replace("sweep.csv", "sweep.npz")
    (tmp_path / "study.toml").write_text(text)
    study = dsm_jax.load_sweep(tmp_path / "study.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        here = dsm_jax.run_sweep(study)
        there = dsm_jax.run_sweep(study, backend="ray", chunks_per_task=2)
    assert here.keys() == there.keys() and "force" in there
    for key in here:
        assert np.array_equal(here[key], there[key]), key

    dists = {"velocity": dsm_jax.Uniform(85.0, 150.0)}
    a = dsm_jax.global_sensitivity(scenario, dists, 16, bootstrap=50, chunk=8)
    b = dsm_jax.global_sensitivity(scenario, dists, 16, bootstrap=50, chunk=8, backend="ray")
    assert a.as_dict() == b.as_dict()


@pytest.mark.slow
def test_failed_solves_report_their_cases(cluster, scenario):
    short = scenario.replace(model=starved(scenario.model))
    with pytest.raises(
        dsm_jax.SolveError, match=r"(?s)10 of 10 cases have no result.*maximum number of solver steps"
    ):
        distributed.evaluate_cases_ray(short, ["velocity"], VALUES, chunk=4)


@pytest.mark.slow
def test_kept_failures_are_the_local_failed_rows(cluster, scenario):
    """With failures = "keep" the Ray table is the local one, failed rows included."""
    short = scenario.replace(model=starved(scenario.model))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        kept = dsm_jax.evaluate_cases(short, ["velocity"], VALUES, chunk=4, failures="keep")
        out = distributed.evaluate_cases_ray(short, ["velocity"], VALUES, chunk=4, failures="keep")
    assert set(out["status"]) == {"failed"}
    assert all("maximum number of solver steps" in e for e in out["error"])
    for key in kept:
        assert np.array_equal(out[key], kept[key], equal_nan=out[key].dtype.kind == "f"), key
