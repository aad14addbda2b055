"""A Dask result reported lost just after it was fetched (issue 21, item 4), reproduced deterministically.

The cause of "ValueError: not enough values to unpack (expected 3, got 1)" after a worker was stopped:
``distributed.cfexecutor._cascade_future`` awaits the Dask future's result, then reads its status; when the
scheduler's ``lost-data`` for that key (the worker holding it stopped) is handled in between, the status is
``"lost"`` and the *result* (the task's list of rows, one row for a one-point task) is unpacked as the
``(type, exception, traceback)`` of an error. Here the same message is handled at the same moment, by the
client's own handler, in an in-process cluster: nothing is timed, nothing is random.
"""
import pytest

distributed = pytest.importorskip("distributed")

from ldvkit import sweep  # noqa: E402
from ldvkit.sweep import metrics as M  # noqa: E402
from ldvkit.sweep.tasks import run_task  # noqa: E402

GRID = {"mass_ratio": [1.0, 0.5]}
OPTS = dict(n_beads=30, energy_at=[10], metrics=["energy_error", "E_lead", "speed_m_s"])


@pytest.fixture
def lost_after_fetch(monkeypatch):
    """Every Dask future's result is reported lost (the client's ``lost-data`` handler runs) right after
    ``Future._result`` fetched it, before its caller reads the future's status."""
    orig = distributed.client.Future._result

    async def _result(self, raiseit=True):
        out = await orig(self, raiseit=raiseit)
        if self.status == "finished":
            self.client._handle_lost_data(key=self.key)      # what the scheduler's "lost-data" message does
        return out

    monkeypatch.setattr(distributed.client.Future, "_result", _result)


@pytest.fixture(scope="module")
def executor():
    with sweep.dask_executor("local", n_workers=1, processes=False) as ex:
        yield ex


def test_client_executor_unpacks_a_lost_result_as_an_error(executor, lost_after_fetch):
    # the cause, shown on distributed's own concurrent.futures executor: the rows come back as an "error"
    point = sweep.resolve_points(GRID, **{k: v for k, v in OPTS.items() if k != "metrics"})[0]
    mspec = M.resolve_metrics(OPTS["metrics"])
    fut = executor.submit(run_task, [point], mspec, point.v0)
    with pytest.raises(ValueError, match=r"not enough values to unpack \(expected 3, got 1\)"):
        fut.result(timeout=60)


def test_sweep_on_dask_keeps_a_result_reported_lost_after_fetch(executor, lost_after_fetch):
    ref = sweep.run(GRID, jobs=1, **OPTS)
    df = sweep.run(GRID, executor=executor, **OPTS)
    assert list(df["status"]) == ["ok", "ok"], list(df["error"])
    cols = [c for c in ref.columns if c != "wall_s"]
    assert (df[cols].to_numpy() == ref[cols].to_numpy()).all()


def test_sweep_on_dask_without_interference(executor):
    # the same sweep on the same executor, nothing lost: the same rows as the serial run
    ref = sweep.run(GRID, jobs=1, **OPTS)
    df = sweep.run(GRID, executor=executor, **OPTS)
    cols = [c for c in ref.columns if c != "wall_s"]
    assert (df[cols].to_numpy() == ref[cols].to_numpy()).all()
