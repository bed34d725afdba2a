"""bench_lockstep.py runs real controller processes over DDS and prints its table."""

import re
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "bench_lockstep.py"
ROW = re.compile(r"^(\d+ process(?:es)?|\d+ nodes in one process)\s+(SHM\+UDP \(project\)|UDPv4 only)\s+"
                 r"([0-9.]+)\s+([0-9.]+)\s+([0-9.]+)$")


def test_bench_lockstep_prints_the_floor_per_tick_for_each_layout_and_transport():
    proc = subprocess.run([sys.executable, str(BENCH), "--controllers", "1", "2", "--ticks", "40", "--repeats", "1"],
                          capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    rows = [m.groups() for m in map(ROW.match, proc.stdout.splitlines()) if m]
    layouts = {(form, transport) for form, transport, *_ in rows}
    assert layouts == {("1 process", "SHM+UDP (project)"), ("1 process", "UDPv4 only"),
                       ("2 processes", "SHM+UDP (project)"), ("2 processes", "UDPv4 only"),
                       ("2 nodes in one process", "SHM+UDP (project)")}
    for _, _, ms_per_tick, p90_ms, ceiling in rows:
        assert float(ms_per_tick) > 0.0 and float(p90_ms) > 0.0
        assert abs(float(ceiling) - 5.0 / float(ms_per_tick)) < 0.02 * float(ceiling) + 0.01
