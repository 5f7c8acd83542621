import os
import shutil
import subprocess
import sys

import pytest

from screwgrasp.cli.serve import default_workers


def test_the_default_is_one_worker_per_cpu_the_process_may_use():
    assert default_workers() == len(os.sched_getaffinity(0))


@pytest.mark.skipif(shutil.which("taskset") is None, reason="needs taskset (util-linux)")
def test_a_process_pinned_to_one_cpu_gets_one_worker():
    cpu = str(min(os.sched_getaffinity(0)))
    probe = "from screwgrasp.cli.serve import default_workers; print(default_workers())"
    command = ["taskset", "-c", cpu, sys.executable, "-c", probe]
    out = subprocess.run(command, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "1"
