"""The SLURM scripts under slurm/: syntax, shellcheck, the exact lines of their dry runs,
the resubmission decision, and one real run of run.sbatch with mpiexec outside SLURM.

Nothing here needs SLURM: outside a job the scripts take the job's shape from their own
#SBATCH lines or from the SLURM_* variables a test sets.
"""
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from sphmpi.parallel.launch import find_mpiexec, mpi_flavour, mpiexec_command

from polling import wait_for

ROOT = Path(__file__).resolve().parents[2]
SLURM = ROOT / "slurm"
RUN = SLURM / "run.sbatch"
STRONG = SLURM / "strong_scaling.sbatch"
WEAK = SLURM / "weak_scaling.sbatch"
SCRIPTS = [RUN, STRONG, WEAK]
SCENE = ROOT / "cases" / "taylor_green_2d.toml"
PY = sys.executable
LABELS = ("env", "warmup", "run", "resubmit", "submit")
# Variables of the scripts that must not leak in from the environment running the tests.
OWN = {"SCENE", "OUT", "EXTRA", "LAUNCHER", "SRUN_MPI", "MPIEXEC", "MPIEXEC_FLAGS", "PYTHON",
       "THREADS", "RESTART", "WARMUP", "WARMUP_ARGS", "DRY_RUN", "NODE_COUNTS", "DX", "STEPS",
       "DIM", "SCALING_NODES", "SIMULATED_STATUS", "SIMULATED_SIGNAL", "SPHMPI_SBATCH",
       "SPHMPI_SCRIPT", "SPHMPI_RESUBMITS", "SPHMPI_MAX_RESUBMITS", "SPHMPI_LAST_STEP",
       "SPHMPI_CACHE_DIR", "NUMBA_CACHE_DIR", "OMP_NUM_THREADS", "NUMBA_NUM_THREADS",
       "STOP_FILE_GRACE"}


def environment(tmp_path, **values):
    env = {k: v for k, v in os.environ.items() if not k.startswith("SLURM_") and k not in OWN}
    env.update(PATH=f"{Path(PY).parent}{os.pathsep}{env.get('PATH', '')}", PYTHON=PY,
               TMPDIR=str(tmp_path), SCENE=str(SCENE), OUT=str(tmp_path / "out"))
    env.update({k: str(v) for k, v in values.items()})
    return env


def dry(script, tmp_path, **values):
    """Run ``script --dry-run``; (exit status, {label: [command words, ...]}, stderr)."""
    done = subprocess.run(["bash", str(script), "--dry-run"], cwd=ROOT, capture_output=True,
                          text=True, timeout=60, env=environment(tmp_path, **values))
    lines = {}
    for line in done.stdout.splitlines():
        label, _, command = line.partition(": ")
        if label in LABELS:
            lines.setdefault(label, []).append(shlex.split(command))
    return done.returncode, lines, done.stderr


SHAPE = {"SLURM_JOB_NUM_NODES": 4, "SLURM_NTASKS_PER_NODE": 8, "SLURM_CPUS_PER_TASK": 2}
EXTRA = '--set dx=0.05 --set "output.fields=[\\"x\\", \\"v\\"]"'
EXTRA_WORDS = ["--set", "dx=0.05", "--set", 'output.fields=["x", "v"]']


def srun(nodes, ranks, cpus):
    return ["srun", f"--nodes={nodes}", f"--ntasks={ranks}", f"--cpus-per-task={cpus}",
            "--cpu-bind=cores", "--kill-on-bad-exit=1"]


def mpiexec(ranks, cpus, argv):
    exe = find_mpiexec()
    flags = {"mpich": ["-bind-to", f"core:{cpus}"],
             "openmpi": ["--map-by", f"slot:PE={cpus}", "--bind-to", "core"]}
    cmd = mpiexec_command(ranks, argv, mpiexec=exe)
    at = cmd.index("-n")
    return cmd[:at] + flags.get(mpi_flavour(exe), []) + cmd[at:]


def checkpoint(out, step=10):
    (out / "checkpoints").mkdir(parents=True, exist_ok=True)
    (out / "checkpoints" / f"checkpoint_{step:09d}.h5").touch()


def card(out, **fields):
    out.mkdir(parents=True, exist_ok=True)
    (out / "run.json").write_text(json.dumps(fields))


# --- syntax --------------------------------------------------------------------------

@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_bash_reads_the_script(script):
    done = subprocess.run(["bash", "-n", str(script)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_shellcheck_finds_nothing(script):
    if shutil.which("shellcheck") is None:
        pytest.skip("shellcheck is not installed (apt-get install shellcheck)")
    done = subprocess.run(["shellcheck", str(script)], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout


def test_strong_and_weak_scripts_are_the_same_below_their_kind_line():
    def body(path):
        return path.read_text().split("\nKIND=", 1)[1].split("\n", 1)[1]
    assert body(STRONG) == body(WEAK)
    assert "\nKIND=strong " in STRONG.read_text() and "\nKIND=weak " in WEAK.read_text()


# --- run.sbatch: the lines of a dry run ----------------------------------------------

def test_a_fresh_start_warms_the_cache_then_runs_without_restart(tmp_path):
    cache = tmp_path / "shared" / "cache"
    status, lines, _ = dry(RUN, tmp_path, EXTRA=EXTRA, SPHMPI_CACHE_DIR=cache,
                           SIMULATED_STATUS=0, **SHAPE)
    out = str(tmp_path / "out")
    assert status == 0
    assert lines["env"] == [[f"SPHMPI_CACHE_DIR={cache}", f"NUMBA_CACHE_DIR={cache}/numba",
                             "OMP_NUM_THREADS=2", "NUMBA_NUM_THREADS=2"]]
    assert lines["warmup"] == [[PY, "-m", "sphmpi", "run", str(SCENE), "--out",
                                f"{tmp_path}/sphmpi-warmup-0", *EXTRA_WORDS, "--threads", "2",
                                "--max-steps", "1", "--quiet"]]
    assert lines["run"] == [srun(4, 32, 2) + [PY, "-m", "sphmpi", "run", str(SCENE), "--out",
                                              out, "--threads", "2", *EXTRA_WORDS]]
    assert "resubmit" not in lines


def test_a_checkpoint_in_out_makes_it_a_restart_without_warm_up(tmp_path):
    checkpoint(tmp_path / "out")
    _, lines, _ = dry(RUN, tmp_path, SIMULATED_STATUS=0, **SHAPE)
    assert lines["run"] == [srun(4, 32, 2) + [PY, "-m", "sphmpi", "run", str(SCENE), "--out",
                                              str(tmp_path / "out"), "--restart",
                                              "--threads", "2"]]
    assert "warmup" not in lines
    _, lines, _ = dry(RUN, tmp_path, SIMULATED_STATUS=0, WARMUP="yes",
                      WARMUP_ARGS="--set dx=0.1", **SHAPE)
    assert lines["warmup"] == [[PY, "-m", "sphmpi", "run", str(SCENE), "--out",
                                f"{tmp_path}/sphmpi-warmup-0", "--threads", "2",
                                "--set", "dx=0.1", "--max-steps", "1", "--quiet"]]
    _, lines, _ = dry(RUN, tmp_path, SIMULATED_STATUS=0, RESTART="no", **SHAPE)
    assert "--restart" not in lines["run"][0] and "warmup" in lines


def test_defaults_come_from_the_sbatch_lines_and_threads_and_launcher_are_settable(tmp_path):
    _, lines, _ = dry(RUN, tmp_path, SIMULATED_STATUS=0, THREADS=4, SRUN_MPI="pmix")
    # #SBATCH --nodes=2 --ntasks-per-node=32 --cpus-per-task=1; 4 threads on 1 CPU each
    assert lines["run"][0][:8] == srun(2, 64, 1) + ["--mpi=pmix", PY]
    assert lines["run"][0][-2:] == ["--threads", "4"]
    assert "OMP_NUM_THREADS=4" in lines["env"][0] and "NUMBA_NUM_THREADS=4" in lines["env"][0]


def test_the_mpiexec_launcher_uses_the_package_helper_and_binds_cores(tmp_path):
    checkpoint(tmp_path / "out")
    _, lines, _ = dry(RUN, tmp_path, LAUNCHER="mpiexec", SIMULATED_STATUS=0, **SHAPE)
    argv = [PY, "-m", "sphmpi", "run", str(SCENE), "--out", str(tmp_path / "out"),
            "--restart", "--threads", "2"]
    assert lines["run"] == [mpiexec(32, 2, argv)]
    _, lines, _ = dry(RUN, tmp_path, LAUNCHER="mpiexec", MPIEXEC_FLAGS="", SIMULATED_STATUS=0,
                      **SHAPE)
    assert lines["run"] == [mpiexec_command(32, argv, mpiexec=find_mpiexec())]


def test_an_unknown_launcher_is_refused(tmp_path):
    status, _, stderr = dry(RUN, tmp_path, LAUNCHER="aprun")
    assert status == 2 and "LAUNCHER must be srun or mpiexec" in stderr


@pytest.mark.parametrize("grace", ["soon", "-5", "1.5", ""])
def test_a_stop_file_grace_that_is_not_whole_seconds_is_refused(tmp_path, grace):
    status, _, stderr = dry(RUN, tmp_path, STOP_FILE_GRACE=grace)
    if grace == "":       # unset: the default, 60
        assert status == 0, stderr
    else:
        assert status == 2 and f"STOP_FILE_GRACE must be a whole number of seconds, " \
            f"not '{grace}'" in stderr


# --- run.sbatch: what follows the run ------------------------------------------------

def resubmit_line(**export):
    values = {"SPHMPI_RESUBMITS": 1, "SPHMPI_LAST_STEP": "", "RESTART": "yes", **export}
    exports = ",".join(f"{k}={v}" for k, v in values.items())
    return ["sbatch", "--parsable", f"--export=ALL,{exports}", "--dependency=afterany:0",
            "--job-name=sphmpi", "--nodes=4", "--ntasks-per-node=8", "--cpus-per-task=2",
            "--time=24:00:00", str(RUN)]


def test_status_4_resubmits_the_same_job_shape_with_restart(tmp_path):
    status, lines, _ = dry(RUN, tmp_path, **SHAPE)   # a dry run plays status 4
    assert status == 0 and lines["resubmit"] == [resubmit_line()]


@pytest.mark.parametrize("code", [0, 2, 3, 1])
def test_any_other_status_ends_the_chain_with_that_status(code, tmp_path):
    status, lines, stderr = dry(RUN, tmp_path, SIMULATED_STATUS=code, **SHAPE)
    assert status == code and "resubmit" not in lines, stderr


def test_the_resubmission_count_is_passed_on_and_its_limit_honoured(tmp_path):
    _, lines, _ = dry(RUN, tmp_path, SPHMPI_RESUBMITS=2, SPHMPI_MAX_RESUBMITS=3, **SHAPE)
    assert lines["resubmit"] == [resubmit_line(SPHMPI_RESUBMITS=3)]
    status, lines, stderr = dry(RUN, tmp_path, SPHMPI_RESUBMITS=3, SPHMPI_MAX_RESUBMITS=3,
                                **SHAPE)
    assert status == 4 and "resubmit" not in lines and "SPHMPI_MAX_RESUBMITS=3" in stderr
    status, lines, _ = dry(RUN, tmp_path, SPHMPI_RESUBMITS=20, **SHAPE)   # default limit 20
    assert status == 4 and "resubmit" not in lines


def test_a_users_stop_file_or_scancel_ends_the_chain_the_time_warning_does_not(tmp_path):
    card(tmp_path / "out", steps=10, stopped={"reason": "stop file"})
    status, lines, _ = dry(RUN, tmp_path, **SHAPE)
    assert status == 4 and "resubmit" not in lines
    # The shell got SLURM's warning: the stop file was its own fallback.
    status, lines, _ = dry(RUN, tmp_path, SIMULATED_SIGNAL="USR1", **SHAPE)
    assert status == 0 and lines["resubmit"] == [resubmit_line(SPHMPI_LAST_STEP=10)]
    card(tmp_path / "out", steps=10, stopped={"reason": "signal"})
    status, lines, _ = dry(RUN, tmp_path, SIMULATED_SIGNAL="TERM", **SHAPE)
    assert status == 4 and "resubmit" not in lines
    card(tmp_path / "out", steps=10, stopped={"reason": "wall-time limit"})
    assert "resubmit" in dry(RUN, tmp_path, **SHAPE)[1]


def test_a_job_without_progress_is_not_resubmitted(tmp_path):
    card(tmp_path / "out", steps=10, stopped={"reason": "signal"})
    status, lines, stderr = dry(RUN, tmp_path, SPHMPI_LAST_STEP=10, **SHAPE)
    assert status == 4 and "resubmit" not in lines and "no progress" in stderr
    _, lines, _ = dry(RUN, tmp_path, SPHMPI_LAST_STEP=5, **SHAPE)
    assert lines["resubmit"] == [resubmit_line(SPHMPI_LAST_STEP=10)]


def test_inside_a_job_the_resubmission_keeps_its_partition_account_and_name(tmp_path):
    job = {"SLURM_JOB_ID": 777, "SLURM_JOB_NAME": "db3d", "SLURM_JOB_NUM_NODES": 3,
           "SLURM_NTASKS": 12, "SLURM_CPUS_PER_TASK": 1, "SLURM_JOB_PARTITION": "big",
           "SLURM_JOB_ACCOUNT": "proj7"}
    _, lines, _ = dry(RUN, tmp_path, PATH=f"{Path(PY).parent}:/usr/bin:/bin", **job)
    # no --ntasks-per-node in this job: the task count is passed instead; no squeue
    # here, so the time limit is the script's own
    assert lines["run"][0][:6] == srun(3, 12, 1)
    assert lines["resubmit"] == [[
        "sbatch", "--parsable", "--export=ALL,SPHMPI_RESUBMITS=1,SPHMPI_LAST_STEP=,RESTART=yes",
        "--dependency=afterany:777", "--job-name=db3d", "--nodes=3", "--ntasks=12",
        "--cpus-per-task=1", "--time=24:00:00", "--partition=big", "--account=proj7",
        str(RUN)]]
    assert lines["warmup"][0][5:7] == ["--out", f"{tmp_path}/sphmpi-warmup-777"]


# --- the scaling scripts -------------------------------------------------------------

def scaling_run(kind, nodes, dx, tmp_path, ranks_per_node=8, cpus=2):
    return srun(nodes, nodes * ranks_per_node, cpus) + [
        PY, "-m", "sphmpi", "run", str(SCENE), "--out", f"{tmp_path}/out/{kind}/n{nodes}",
        "--threads", str(cpus), "--max-steps", "20", "--quiet", "--set", f"dx={dx}"]


@pytest.mark.parametrize("script, kind", [(STRONG, "strong"), (WEAK, "weak")])
def test_outside_a_job_one_job_is_submitted_per_node_count(script, kind, tmp_path):
    status, lines, _ = dry(script, tmp_path, NODE_COUNTS="1 4 16", DX=0.01, STEPS=20, **SHAPE)
    assert status == 0
    assert lines["submit"] == [["sbatch", "--parsable", f"--nodes={n}",
                                f"--job-name=sphmpi-{kind}-n{n}",
                                f"--export=ALL,SCALING_NODES={n}", str(script)]
                               for n in (1, 4, 16)]
    # dim 2: weak scaling divides dx by sqrt(nodes), as tools/scaling.py does per rank
    dx = {n: repr(0.01 / n ** 0.5) if kind == "weak" else "0.01" for n in (1, 4, 16)}
    assert dx[4] == ("0.005" if kind == "weak" else "0.01")
    assert lines["run"] == [scaling_run(kind, n, dx[n], tmp_path) for n in (1, 4, 16)]
    # every warm-up is one serial step at the base dx
    assert lines["warmup"] == [[PY, "-m", "sphmpi", "run", str(SCENE), "--out",
                                f"{tmp_path}/sphmpi-warmup-0-n{n}", "--threads", "2",
                                "--set", "dx=0.01", "--max-steps", "1", "--quiet"]
                               for n in (1, 4, 16)]


def test_an_array_task_takes_its_node_count_from_the_list(tmp_path):
    status, lines, _ = dry(STRONG, tmp_path, NODE_COUNTS="1 2 4", SLURM_ARRAY_TASK_ID=2,
                           DX=0.01, STEPS=20, **SHAPE)
    assert status == 0 and "submit" not in lines
    assert lines["run"] == [scaling_run("strong", 4, "0.01", tmp_path)]
    status, _, stderr = dry(STRONG, tmp_path, NODE_COUNTS="1 2", SLURM_ARRAY_TASK_ID=5)
    assert status == 2 and "no entry in NODE_COUNTS" in stderr


def test_without_dx_the_scenes_own_dx_is_the_base(tmp_path):
    scene_dx = tomllib.loads(SCENE.read_text())["dx"]
    _, lines, _ = dry(WEAK, tmp_path, SCALING_NODES=4, STEPS=20, **SHAPE)
    assert lines["run"] == [scaling_run("weak", 4, repr(scene_dx / 4 ** 0.5), tmp_path)]


# --- real runs outside SLURM, with mpiexec -------------------------------------------

def test_run_sbatch_stops_on_sigusr1_with_a_checkpoint_and_resubmits_itself(tmp_path):
    """The batch shell gets SIGUSR1 (as with --signal=B:USR1@...), forwards it through
    mpiexec to both ranks, which checkpoint and exit 4; the shell calls sbatch (a fake
    that records its arguments and environment); the job it asked for, run with those
    variables, continues from the checkpoint and ends with status 0."""
    fake = tmp_path / "sbatch"
    fake.write_text(f'#!/bin/bash\nprintf "%s\\n" "$@" > {tmp_path}/args\n'
                    f'env > {tmp_path}/env\necho 4242\n')
    fake.chmod(0o755)
    out = tmp_path / "out"
    # A fallback stop file long after the forwarded signal: only the signal can stop it.
    values = dict(LAUNCHER="mpiexec", SLURM_JOB_NUM_NODES=1, SLURM_NTASKS_PER_NODE=2,
                  SLURM_CPUS_PER_TASK=1, SPHMPI_SBATCH=fake, SLURM_MEM_PER_CPU=100,
                  STOP_FILE_GRACE=600,
                  EXTRA="--set dx=0.05 --set time.t_end=1000 --max-steps 1000000 --quiet")
    job = subprocess.Popen(["bash", str(RUN)], cwd=ROOT, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True,
                           env=environment(tmp_path, **values))
    try:
        assert wait_for(lambda: (out / "snapshots" / "snapshot_000000.h5").exists())
        time.sleep(1.0)
        job.send_signal(signal.SIGUSR1)   # to the batch shell only
        stdout, stderr = job.communicate(timeout=120)
    finally:
        job.kill()
    assert job.returncode == 0, stderr[-3000:]
    assert "SIGUSR1" in stderr and "stopped (signal)" in stderr and "submitted job 4242" in stderr
    steps = json.loads((out / "run.json").read_text())["steps"]
    assert (out / "checkpoints" / f"checkpoint_{steps:09d}.h5").exists()
    assert not (out / "stop").exists()          # its fallback stop file is gone
    args = (tmp_path / "args").read_text().split("\n")[:-1]
    assert args == ["--parsable",
                    f"--export=ALL,SPHMPI_RESUBMITS=1,SPHMPI_LAST_STEP={steps},RESTART=yes",
                    "--dependency=afterany:0", "--job-name=sphmpi", "--nodes=1",
                    "--ntasks-per-node=2", "--cpus-per-task=1", "--time=24:00:00", str(RUN)]
    env = dict(line.split("=", 1) for line in (tmp_path / "env").read_text().splitlines()
               if "=" in line)
    assert not [k for k in env if k.startswith("SLURM_")]   # no leak into the next job
    assert env["SCENE"] == str(SCENE) and env["OUT"] == str(out)
    # The next job: the exported variables, a few more steps, then done.
    values.update(SPHMPI_RESUBMITS=1, SPHMPI_LAST_STEP=steps, RESTART="yes",
                  EXTRA=f"--set dx=0.05 --set time.t_end=1000 --max-steps {steps + 3} --quiet")
    done = subprocess.run(["bash", str(RUN)], cwd=ROOT, capture_output=True, text=True,
                          timeout=120, env=environment(tmp_path, **values))
    assert done.returncode == 0, done.stderr[-3000:]
    assert "restarting from" in done.stderr and "warm-up skipped" in done.stderr
    assert json.loads((out / "run.json").read_text())["steps"] == steps + 3


def test_a_launcher_that_does_not_forward_sigusr1_is_stopped_by_the_fallback_stop_file(
        tmp_path):
    """A fake srun that keeps SIGUSR1 to itself: STOP_FILE_GRACE seconds later the batch
    shell writes OUT/stop, the run stops with a checkpoint, the shell resubmits (it was
    the time-limit warning, not a user's stop file) and removes the file it wrote."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "srun").write_text(
        "#!/bin/bash\n"
        "trap 'echo \"fake srun: SIGUSR1 kept, not forwarded\" >&2' USR1\n"
        'while [[ $1 == --* ]]; do shift; done\n'
        '"$@" &\npid=$!\n'
        'while :; do wait "$pid"; s=$?; kill -0 "$pid" 2>/dev/null || exit "$s"; done\n')
    (bin_dir / "sbatch").write_text("#!/bin/bash\necho 4343\n")
    for tool in ("srun", "sbatch"):
        (bin_dir / tool).chmod(0o755)
    out = tmp_path / "out"
    env = environment(tmp_path, LAUNCHER="srun", SLURM_JOB_NUM_NODES=1,
                      SLURM_NTASKS_PER_NODE=1, SLURM_CPUS_PER_TASK=1, STOP_FILE_GRACE=2,
                      SPHMPI_SBATCH=bin_dir / "sbatch",
                      EXTRA="--set dx=0.05 --set time.t_end=1000 --max-steps 1000000 --quiet")
    env["PATH"] = f"{bin_dir}{os.pathsep}{env['PATH']}"
    job = subprocess.Popen(["bash", str(RUN)], cwd=ROOT, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert wait_for(lambda: (out / "snapshots" / "snapshot_000000.h5").exists())
        job.send_signal(signal.SIGUSR1)
        stdout, stderr = job.communicate(timeout=120)
    finally:
        job.kill()
    assert job.returncode == 0, stderr[-3000:]
    assert "SIGUSR1 kept" in stderr and "2 s after SIGUSR1: writing" in stderr
    assert "stopped: stop file" in stderr and "submitted job 4343" in stderr
    steps = json.loads((out / "run.json").read_text())["steps"]
    assert (out / "checkpoints" / f"checkpoint_{steps:09d}.h5").exists()
    assert not (out / "stop").exists()


def test_a_scaling_job_writes_its_run_card_where_the_layout_says(tmp_path):
    values = dict(LAUNCHER="mpiexec", SCALING_NODES=1, SLURM_NTASKS_PER_NODE=2,
                  SLURM_CPUS_PER_TASK=1, DX=0.05, STEPS=3)
    done = subprocess.run(["bash", str(STRONG)], cwd=ROOT, capture_output=True, text=True,
                          timeout=120, env=environment(tmp_path, **values))
    assert done.returncode == 0, done.stderr[-3000:]
    run_card = json.loads((tmp_path / "out" / "strong" / "n1" / "run.json").read_text())
    assert run_card["ranks"] == 2 and run_card["threads"] == 1 and run_card["steps"] == 3
    assert {"loop_time_s", "phases", "n_particles", "halo_fraction"} <= set(run_card)
    scene = tomllib.loads((tmp_path / "out" / "strong" / "n1" / "scene.toml").read_text())
    assert scene["dx"] == 0.05
