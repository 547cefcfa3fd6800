#!/usr/bin/env python3
"""Runs one bad or extreme input of every hardening class through the release binary and prints
its exit code (against the README's contract), wall time and peak memory.

    python3 scripts/hardening-classes.py [--bin target/release/redplan]

Exit 0 when every class exits as the contract says (with the words its message must have),
under 2 s and 500 MB; the table says which did not (a missing word shows as exit code -1). Standard library only; run from the repository root.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SECONDS = 2.0
MEGABYTES = 500.0


def ur5_text() -> str:
    return (ROOT / "models" / "ur5.urdf").read_text()


def with_limit(text: str, joint: str, lower: float, upper: float) -> str:
    at = text.index(f'<joint name="{joint}"')
    start = text.index("<limit", at)
    end = text.index("/>", start) + 2
    limit = re.sub(r'lower="[^"]*"', f'lower="{lower}"', text[start:end])
    limit = re.sub(r'upper="[^"]*"', f'upper="{upper}"', limit)
    return text[:start] + limit + text[end:]


class Cases:
    def __init__(self, binary: str, work: Path) -> None:
        self.binary = binary
        self.work = work
        self.rows: list[tuple[str, int, int, float, float, str]] = []

    def file(self, name: str, text: str) -> str:
        path = self.work / name
        path.write_text(text)
        return str(path)

    def example(self, name: str) -> str:
        out = subprocess.run([self.binary, "scenario", "--example", name], capture_output=True, text=True)
        return out.stdout

    def urdf_scenario(self, name: str, urdf: str) -> str:
        file = self.file(name + ".urdf", urdf)
        return self.file(name + ".toml", self.example("ur5-weld-line").replace('model = "ur5"', f'file = "{file}"'))

    def run(self, what: str, expected: int, args: list[str], words: tuple[str, ...] = ()) -> None:
        timed = ["/usr/bin/time", "-f", "%e %M", self.binary, *args]
        out = subprocess.run(timed, capture_output=True, text=True, timeout=600)
        lines = out.stderr.strip().splitlines()
        seconds, kilobytes = (float(x) for x in lines[-1].split())
        said = [line for line in lines[:-1] if line.strip() and not line.startswith("Command exited")]
        errors = [line for line in said if "error" in line]
        message = (errors or said or out.stdout.strip().splitlines() or [""])[0 if errors else -1]
        missing = [w for w in words if w not in out.stderr + out.stdout]
        code = out.returncode if not missing else -1
        self.rows.append((what, expected, code, seconds, kilobytes / 1024.0, message[:150]))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", default=str(ROOT / "target" / "release" / "redplan"))
    binary = parser.parse_args().bin
    with tempfile.TemporaryDirectory(prefix="redplan-classes-") as tmp:
        work = Path(tmp)
        c = Cases(binary, work)
        ur5 = ur5_text()
        cycle = ur5.replace(
            "</robot>",
            '<joint name="back" type="fixed"><parent link="tool0"/><child link="world"/></joint></robot>',
        )
        c.run("URDF joint cycle through the root", 2, ["plan", c.urdf_scenario("cycle", cycle), "-q"], ("cycle.urdf", "'back'"))
        deep = ur5.replace("</robot>", "<a>" * 200_000 + "</a>" * 200_000 + "</robot>")
        c.run("URDF nested 200 000 levels", 2, ["plan", c.urdf_scenario("deep", deep), "-q"], ("deep.urdf", "nested more than 64 levels"))
        bad_inertia = ur5.replace('ixx="0.00443333156"', 'ixx="0.1"', 1)  # above iyy + izz
        c.run("URDF link inertia no body has", 2, ["plan", c.urdf_scenario("inertia", bad_inertia), "-q"], ("inertia.urdf", "link 'base_link'"))
        for budget in ["1e19", "1e308"]:
            c.run(f"bound --time-budget {budget}", 2, ["bound", "--time-budget", budget, "--quiet"], ("--time-budget",))
        c.run("map far outside the reach", 1, ["map", "--x=40:50:3", "--y=40:50:3", "--out-dir", str(work / "far"), "-q"], ("no placement",))
        # map.csv: a link to /dev/zero, and a sparse file of 1.5 GiB.
        for name, make in [
            ("zero", lambda p: os.symlink("/dev/zero", p)),
            ("huge", lambda p: open(p, "wb").truncate(3 << 29)),
        ]:
            out_dir = work / f"map-{name}"
            out_dir.mkdir()
            make(out_dir / "map.csv")
            c.run(f"map.csv {name}", 2, ["map", "--x=0.3:0.4:2", "--y=0.3:0.4:2", "--out-dir", str(out_dir), "-q"], ("map.csv",))
        # Joint limits: an elbow no roll keeps within [1.70, 1.85]; a seed outside +-0.1.
        for name, lower, upper, code in [("elbow-narrow", 1.70, 1.85, 1), ("elbow-seed", -0.1, 0.1, 2)]:
            scenario = c.urdf_scenario(name, with_limit(ur5, "elbow_joint", lower, upper))
            c.run(f"UR5 elbow limited to [{lower}, {upper}]", code, ["plan", scenario, "-q"], ("elbow_joint",))
        panda = re.sub(r"panda_finger_joint1 = [0-9.]+", "panda_finger_joint1 = 1.0", c.example("panda-circle"))
        c.run("locked joint outside its limits", 2, ["scenario", "--check", c.file("locked.toml", panda)], ("arm.urdf.locked.panda_finger_joint1", "limits"))
        tiny = c.example("ur5-torch-circle")
        tiny = re.sub(r"radius = [0-9.e-]+", "radius = 1e-300", tiny, count=1)
        c.run("spatial seam radius 1e-300", 2, ["plan", c.file("tiny.toml", tiny), "-q"], ("path.seam.radius",))
        # bound --plan with a plan of another scenario.
        plan = str(work / "plan.json")
        subprocess.run([binary, "plan", "-q", "--out", plan], check=True, capture_output=True)
        heavier = re.sub(r"mass = ([0-9.]+)", lambda m: f"mass = {2 * float(m.group(1))}", c.example("paper"), count=1)
        c.run("bound --plan of another scenario", 2, ["bound", c.file("heavier.toml", heavier), "--plan", plan, "--quiet"], ("--plan",))
        # A resumed map whose CSV was edited to claim 99 m/s.
        out_dir = work / "map-edited"
        grid = ["map", "--x=0.35:0.4:2", "--y=0.0:0.05:2", "--planner", "fixed", "--out-dir", str(out_dir), "-q"]
        subprocess.run([binary, *grid], capture_output=True)
        csv = out_dir / "map.csv"
        if csv.exists():
            rows = csv.read_text().splitlines()
            at = next(i for i, row in enumerate(rows) if not row.startswith("#"))
            k = rows[at].split(",").index("speed_m_s")
            certified = next(i for i in range(at + 1, len(rows)) if ",certified," in rows[i])
            cells = rows[certified].split(",")
            cells[k] = "99"
            rows[certified] = ",".join(cells)
            csv.write_text("\n".join(rows[:-1]) + "\n")
        c.run("resumed map with an edited speed", 2, grid, ("map.csv", "line"))
        blocker = c.file("blocker", "a file")
        c.run("map --out-dir that cannot be created", 3, ["map", "--x=0.3:0.4:2", "--y=0.3:0.4:2", "--out-dir", blocker + "/sub", "-q"], ("--out-dir",))
        c.run("plan --speed 1e308", 1, ["plan", "--speed", "1e308", "-q"], ())
        c.run("verify --loop-frequency 1e12", 2, ["verify", plan, "--loop-frequency", "1e12"], ("--loop-frequency",))
        missing = c.example("ur5-weld-line").replace('model = "ur5"', 'file = "no-such.urdf"')
        c.run("missing URDF file", 2, ["plan", c.file("missing.toml", missing), "-q"], ("arm.urdf.file", "no-such.urdf"))
        negative = c.example("paper").replace("torque_max = 6.4", "torque_max = -6.4", 1)
        c.run("torque_max = -6.4", 2, ["scenario", "--check", c.file("negative.toml", negative)], ("torque_max",))
        far = c.example("ur5-torch-circle")
        far = re.sub(r"radius = [0-9.e-]+", "radius = 30.0", far, count=1)
        c.run("URDF seam radius 30 m", 2, ["plan", c.file("far.toml", far), "-q"], ("path.seam", "reach"))
        c.run("--check on a URDF arm", 0, ["scenario", "--check", c.urdf_scenario("check", ur5)], ("6 joints",))
        # A 0.4 m circle starting near the UR5 (reachable from the seed) whose far side is not.
        partly = (ROOT / "examples" / "scenarios" / "ur5-torch-circle.toml").read_text()
        for old, new in [
            ("center = [0.45, -0.12, 0.2]", "center = [0.8, 0.0, 0.2]"),
            ("radius = 0.03", "radius = 0.4"),
            ("start_direction = [0.0, -1.0, 0.0]", "start_direction = [-1.0, 0.0, 0.0]"),
        ]:
            assert old in partly, old
            partly = partly.replace(old, new)
        c.run("UR5 circle partly out of reach, --check", 2, ["scenario", "--check", c.file("partly.toml", partly)], ("path.seam", "leaves its reach"))
        eta = c.example("panda-circle").replace("eta_joint = 7", "eta_joint = -1")
        c.run("task.eta_joint = -1", 2, ["scenario", "--check", c.file("eta.toml", eta)], ("task.eta_joint", "from 1"))

        bad = 0
        print(f"{'class':44} {'want':>4} {'got':>4} {'s':>7} {'MB':>7}  message")
        for what, expected, code, seconds, megabytes, message in c.rows:
            over = code != expected or seconds > SECONDS or megabytes > MEGABYTES
            bad += over
            mark = "  <-- " if over else "  "
            print(f"{what:44} {expected:>4} {code:>4} {seconds:7.2f} {megabytes:7.1f}{mark}{message}")
        print(f"{len(c.rows)} classes, {bad} not as the contract says or over {SECONDS} s / {MEGABYTES} MB")
        return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
