"""MPI launching and failure behaviour: one rank's exception ends the whole job promptly."""
import subprocess
import sys
import textwrap
import time
from pathlib import Path


from sphmpi.parallel.comm import SerialComm, launched_by_mpi, world
from sphmpi.parallel.launch import mpi_flavour, mpiexec_command

ROOT = Path(__file__).resolve().parents[2]


def test_a_plain_process_is_serial_and_never_imports_mpi4py():
    code = ("import sys; from sphmpi.parallel.comm import world; c = world(); "
            "print(type(c).__name__, c.size, 'mpi4py' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["SerialComm", "1", "False"]
    assert not launched_by_mpi({"PATH": "/usr/bin"})
    assert launched_by_mpi({"PMI_RANK": "0"}) and launched_by_mpi({"OMPI_COMM_WORLD_SIZE": "2"})
    assert isinstance(world(), SerialComm) or launched_by_mpi()


def test_launcher_flags_follow_the_mpi_flavour():
    command = mpiexec_command(4, ["python", "x.py"])
    flavour = mpi_flavour(command[0])
    assert command[-4:] == ["-n", "4", "python", "x.py"]
    if flavour == "mpich":
        assert "--oversubscribe" not in command and "--allow-run-as-root" not in command


def test_reductions_over_two_ranks():
    code = textwrap.dedent("""
        import os
        from sphmpi.parallel.comm import world
        c = world()
        line = f"{c.rank} {c.size} {c.min(c.rank + 1.0)} {c.max(c.rank + 1.0)} {c.sum(c.rank + 1.0)}"
        os.write(1, (line + "\\n").encode())  # one write: the ranks' lines do not interleave
        """)
    done = subprocess.run(mpiexec_command(2, [sys.executable, "-c", code]), capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    lines = sorted(line for line in done.stdout.splitlines() if line.strip())
    assert lines == ["0 2 1.0 2.0 3.0", "1 2 1.0 2.0 3.0"]


def test_an_exception_on_one_rank_aborts_the_job_within_seconds():
    code = textwrap.dedent("""
        import time
        from sphmpi.parallel.comm import install_abort_on_error, world
        c = world()
        install_abort_on_error(c)
        if c.rank == 1:
            raise RuntimeError("injected fault on rank 1")
        c.barrier()  # without the abort, rank 0 would wait here forever
        time.sleep(60)
        """)
    start = time.monotonic()
    done = subprocess.run(mpiexec_command(2, [sys.executable, "-c", code]), capture_output=True,
                          text=True, timeout=120)
    elapsed = time.monotonic() - start
    assert done.returncode != 0
    assert "[rank 1]" in done.stderr and "injected fault on rank 1" in done.stderr
    assert elapsed < 30, f"the job took {elapsed:.0f} s to end"


def test_bad_input_found_on_the_ranks_ends_the_job_with_one_clear_line(tmp_path):
    scene = tmp_path / "bad.toml"
    scene.write_text((ROOT / "cases" / "couette_2d.toml").read_text().replace("\ndx = ", "\ndxx = "))
    start = time.monotonic()
    done = subprocess.run(mpiexec_command(2, [sys.executable, "-m", "sphmpi", "run", scene,
                                              "--max-steps", "1", "--out", tmp_path / "out"]),
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert "dxx" in done.stderr and "Traceback" not in done.stderr
    assert done.stderr.count("did you mean") == 1   # reported once, by rank 0
    assert time.monotonic() - start < 60
