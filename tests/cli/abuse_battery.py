#!/usr/bin/env python3
"""Abuse battery of issue 9: runs the real binary on bad inputs, special-file and clashing
outputs, kills at every write phase and at random times, concurrent runs, NaN and absurd
values, bad NAME=VALUE settings, abbreviated options, oversized inputs and message checks, and
prints per group how many cases were tried, right and wrong (exit 1 if any was wrong).

    tests/cli/abuse_battery.py [build/src/cli/primer]

Not a ctest (about 20 s, and it includes random-time kills); the deterministic cases are in
tests/cli/primer_binary_test.cc. Every scratch directory comes from mkdtemp and is removed."""
import os, subprocess, sys, json, tempfile, shutil, signal, time, random, atexit
SRC = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
P = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(SRC, "build/src/cli/primer"))
results = {}
scratch = []
def cleanup():
    for d in scratch:
        for root, dirs, _ in os.walk(d):
            for x in dirs: os.chmod(os.path.join(root, x), 0o700)
        shutil.rmtree(d, ignore_errors=True)
atexit.register(cleanup)
def rec(group, name, ok, detail=""):
    results.setdefault(group, []).append((name, ok, detail))
def run(args, cwd, env=None, timeout=120):
    e = dict(os.environ); e.update(env or {})
    p = subprocess.run([P] + args, cwd=cwd, env=e, capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout, p.stderr
def fresh():
    d = tempfile.mkdtemp(prefix="primer_battery_")
    scratch.append(d)
    return d
def expect(group, name, args, code, text=None, cwd=None, env=None, check=None):
    d = cwd or fresh()
    rc, out, err = run(args, d, env)
    ok = rc == code and (text is None or text in err + out)
    if ok and check: ok = check(d)
    rec(group, name, ok, f"rc={rc} err={err[:200]!r}")
    return d
mech = open(SRC + "/studies/mechanisms/aerobat.yaml").read()
plant = open(SRC + "/studies/plants/aerobat.yaml").read()
S = ["simulate", "--gnuplot", "none", "--duration", "0.02"]
def SD(d): return ["simulate", "--gnuplot", "none", "--duration", d]
SEN = ["sensitivity", "--samples", "16", "--no-robustness"]
# ---- 1 outputs: special files, inputs, other outputs
G = "1 output layer"
for cmd in (["gait", "--out"], ["gait", "--summary"]):
    for target in ["/dev/null", "/dev/zero", "/dev/full"]:
        expect(G, f"{cmd} {target}", cmd + [target], 2, "character device",
               check=lambda d, t=target: os.path.exists(t) and not os.path.isfile(t))
d = fresh(); os.mkfifo(d + "/f")
expect(G, "gait --out fifo", ["gait", "--out", "f"], 2, "FIFO", cwd=d, check=lambda d: not os.path.isfile(d + "/f"))
d = fresh(); os.mkfifo(d + "/f"); os.symlink("f", d + "/l")
expect(G, "gait --out symlink->fifo", ["gait", "--out", "l"], 2, "FIFO", cwd=d)
d = fresh(); open(d + "/real.csv", "w").write("x"); os.symlink("real.csv", d + "/l.csv")
expect(G, "gait --out symlink->file writes real", ["gait", "--out", "l.csv"], 0, cwd=d,
       check=lambda d: os.path.islink(d + "/l.csv") and open(d + "/real.csv").read().startswith("crank_deg"))
d = fresh(); os.symlink("missing/x.csv", d + "/l.csv")
expect(G, "gait --out dangling symlink", ["gait", "--out", "l.csv"], 2, "symlink to a missing", cwd=d)
d = fresh(); os.mkdir(d + "/dir")
expect(G, "gait --out directory", ["gait", "--out", "dir"], 2, "is a directory", cwd=d)
for cmd in (S, SEN):
    expect(G, f"{cmd[0]} --out /dev/null", cmd + ["--out", "/dev/null"], 2, "not a directory")
    d = fresh(); os.mkfifo(d + "/f")
    expect(G, f"{cmd[0]} --out fifo", cmd + ["--out", "f"], 2, "not a directory", cwd=d)
    d = fresh(); open(d + "/file", "w").write("keep")
    expect(G, f"{cmd[0]} --out regular file", cmd + ["--out", "file"], 2, "not a directory", cwd=d,
           check=lambda d: open(d + "/file").read() == "keep")
d = fresh(); open(d + "/m.yaml", "w").write(mech)
for opt in ("--out", "--summary"):
    expect(G, f"gait --mechanism m.yaml {opt} m.yaml", ["gait", "--mechanism", "m.yaml", opt, "m.yaml"], 2,
           "same file as the input", cwd=d, check=lambda d: open(d + "/m.yaml").read() == mech)
os.link(d + "/m.yaml", d + "/hard.yaml")
expect(G, "gait --out hardlink of input", ["gait", "--mechanism", "m.yaml", "--out", "hard.yaml"], 2,
       "same file as the input", cwd=d, check=lambda d: open(d + "/m.yaml").read() == mech)
expect(G, "gait --out ./m.yaml", ["gait", "--mechanism", "m.yaml", "--out", "./sub/../m.yaml"], 2,
       "same file as the input", cwd=d)
expect(G, "gait --out g --summary g", ["gait", "--out", "g.csv", "--summary", "g.csv"], 2, "same file as")
expect(G, "gait --out g --summary ./g", ["gait", "--out", "g.csv", "--summary", "./g.csv"], 2, "same file as")
for cmd in (S, SEN):
    d = fresh(); os.mkdir(d + "/o"); open(d + "/o/summary.json", "w").write(plant)
    expect(G, f"{cmd[0]} plant inside --out", cmd[:1] + ["--plant", "o/summary.json"] + cmd[1:] + ["--out", "o"], 2,
           "holds the input", cwd=d, check=lambda d: open(d + "/o/summary.json").read() == plant)
d = fresh(); os.mkdir(d + "/o"); open(d + "/m.yaml", "w").write(mech); os.link(d + "/m.yaml", d + "/o/sensitivity.csv")
expect(G, "sensitivity mechanism hardlinked into --out", SEN + ["--mechanism", "m.yaml", "--out", "o"], 2,
       "same file as the input", cwd=d)
for cmd in (S, SEN):
    d = fresh(); os.mkdir(d + "/home"); open(d + "/home/notes.txt", "w").write("precious")
    expect(G, f"{cmd[0]} --out dir of other files", cmd + ["--out", "home"], 2, "did not write", cwd=d,
           check=lambda d: open(d + "/home/notes.txt").read() == "precious")
# no temporaries left in /tmp, dir clean after normal run
for cmd in (S, SEN):
    tmp = fresh()
    d = expect(G, f"{cmd[0]} leaves nothing in TMPDIR", cmd + ["--out", "o"], 0, env={"TMPDIR": tmp},
               check=lambda d, tmp=tmp: os.listdir(tmp) == [] and sorted(os.listdir(d)) == [".o.primer-lock", "o"])
# ---- 2 run directories whole or absent
G = "2 run directories"
def whole(d, files):
    return sorted(os.listdir(d)) == sorted(files + [".primer-run"]) and all(os.path.getsize(os.path.join(d, f)) > 0 for f in files)
SIMF = ["summary.json", "trajectory.csv", "report.html"]; SENF = ["sensitivity.json", "sensitivity.csv", "report.html"]
for cmd, files, phases in ((S, SIMF, ["staged", "write:summary.json", "write:trajectory.csv", "write:report.html", "commit", "swapped"]),
                           (SEN, SENF, ["staged", "write:sensitivity.json", "write:sensitivity.csv", "write:report.html", "commit", "swapped"])):
    d = fresh(); run(cmd + ["--out", "o"], d)
    before = open(d + "/o/" + files[0]).read()
    for ph in phases:
        rc, out, err = run((SD("0.03") if cmd is S else SEN[:1] + ["--samples", "17", "--no-robustness"]) + ["--out", "o"], d, {"PRIMER_TEST_KILL_AT": ph})
        ok = rc == -9 and whole(d + "/o", files)
        after = open(d + "/o/" + files[0]).read()
        ok = ok and ((after == before) if ph != "swapped" else (after != before))
        rc2, _, _ = run(cmd + ["--out", "o"], d)
        ok = ok and rc2 == 0 and sorted(os.listdir(d)) == [".o.primer-lock", "o"] and whole(d + "/o", files)
        before = open(d + "/o/" + files[0]).read()
        rec(G, f"{cmd[0]} kill at {ph}", ok, f"rc={rc}")
# random real kill -9
for cmd, files in ((["simulate", "--duration", "0.2", "--gnuplot", "none"], SIMF), (SEN, SENF)):
    d = fresh(); run(cmd + ["--out", "o"], d); before = open(d + "/o/" + files[0]).read()
    for k in range(8):
        p = subprocess.Popen([P] + cmd + ["--out", "o"], cwd=d, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(random.uniform(0.0, 0.25)); p.kill(); p.wait()
        rec(G, f"{cmd[0]} random kill -9 #{k}", whole(d + "/o", files))
        run(cmd + ["--out", "o"], d)
# concurrency
for cmd, files in ((S, SIMF), (SEN, SENF)):
    d = fresh()
    for rnd in range(3):
        ps = [subprocess.Popen([P] + (SD(str(0.02 + 0.01 * i)) if cmd is S else cmd) + ["--out", "o"], cwd=d,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in range(4)]
        outs = [(p.wait(), p.stderr.read()) for p in ps]
        ok = all(rc == 0 or (rc == 2 and "another primer run" in e) for rc, e in outs) and whole(d + "/o", files)
        if cmd is S and ok:
            dur = json.load(open(d + "/o/summary.json"))["duration_s"]
            last = open(d + "/o/trajectory.csv").read().strip().split("\n")[-1].split(",")[0]
            ok = abs(float(last) - dur) < 2e-3 and open(d + "/o/report.html").read().count("</html>") == 1
        rec(G, f"{cmd[0]} 4 concurrent runs round {rnd}", ok, str([o[0] for o in outs]))
# failed run leaves previous
d = fresh(); run(SEN + ["--out", "o"], d); before = open(d + "/o/sensitivity.json").read()
expect(G, "sensitivity bad sites keeps previous", SEN + ["--sites", "L99", "--out", "o"], 2, "L99", cwd=d,
       check=lambda d: open(d + "/o/sensitivity.json").read() == before)
# gait kill mid-file
d = fresh(); run(["gait", "--out", "g.csv"], d); before = open(d + "/g.csv").read()
rc, _, _ = run(["gait", "--out", "g.csv", "--samples", "720"], d, {"PRIMER_TEST_KILL_AT": "file:g.csv"})
ok = rc == -9 and open(d + "/g.csv").read() == before
run(["gait", "--out", "g.csv"], d)
rec(G, "gait kill mid-write keeps old, next run cleans", ok and os.listdir(d) == ["g.csv"])
# kill during plotting
d = fresh(); tmp = fresh(); open(d + "/gp", "w").write("#!/bin/sh\nexec sleep 2\n"); os.chmod(d + "/gp", 0o755)
p = subprocess.Popen([P, "simulate", "--duration", "0.01", "--gnuplot", d + "/gp", "--out", "o"], cwd=d, env=dict(os.environ, TMPDIR=tmp),
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
time.sleep(0.5); p.kill(); p.wait()
rec(G, "kill while plotting: nothing in TMPDIR, no partial o", os.listdir(tmp) == [] and not os.path.exists(d + "/o"))
# ---- 3 checked before work
G = "3 checked before work"
for cmd in (["gait", "--out"], ["gait", "--summary"]):
    expect(G, f"{cmd} unwritable", cmd + ["/proc/nope/x.csv"], 2, "/proc/nope")
for cmd in (SD("1"), SEN):
    t0 = time.time()
    rc, out, err = run(cmd + ["--out", "/proc/nope/o"], fresh())
    rec(G, f"{cmd[0]} unwritable --out exits before the work", rc == 2 and out == "" and "/proc/nope" in err, err[:100])
d = fresh(); os.mkdir(d + "/ro"); os.chmod(d + "/ro", 0o500)
if os.geteuid() != 0:
    expect(G, "read-only parent", S + ["--out", "ro/o"], 2, "not writable", cwd=d)
# ---- 4 NaN / absurd
G = "4 NaN and absurd values"
def plant_with(a, b):
    d = fresh(); open(d + "/p.yaml", "w").write(plant.replace(a, b)); return d
for a, b, t in [("forward_speed_mps: 2.08", "forward_speed_mps: 1e300", "forward_speed_mps"),
                ("forward_speed_mps: 2.08", "forward_speed_mps: 101", "forward_speed_mps"),
                ("gravity_mps2: 9.81", "gravity_mps2: 0", "gravity_mps2"),
                ("gravity_mps2: 9.81", "gravity_mps2: 1e300", "gravity_mps2"),
                ("shoulder_offset_x_mm: -42", "shoulder_offset_x_mm: -1e9", "shoulder_offset_x_mm")]:
    for cmd in (S, SEN):
        d = plant_with(a, b)
        expect(G, f"{cmd[0]} {b}", cmd[:1] + ["--plant", "p.yaml"] + cmd[1:] + ["--out", "o"], 2, t, cwd=d,
               check=lambda d: not os.path.exists(d + "/o"))
for f in ["1e160", "1e4", "inf", "nan", "0", "-1"]:
    expect(G, f"gait --frequency {f}", ["gait", "--frequency", f], 2, "frequency")
for o, v in [("--forward-speed", "1e300"), ("--roll", "1e300"), ("--roll-rate", "1e300"), ("--pitch-rate", "-1e300"), ("--forward-speed", "-1")]:
    expect(G, f"simulate {o} {v}", S + [o, v], 2, o + " = ")
rc, out, err = run(S + ["--roll-rate", "2e4", "--out", "o"], fresh())
rec(G, "simulate diverging run exit 1 not converged", rc == 1 and "numerical_failure" in err)
# ---- 5 parser / guessing
G = "5 NAME=VALUE parser, option guessing"
for v in ["0x10", "0X1p4", "inf", "nan", "1e999", "", " 1", "1mm", "ten", "1,5"]:
    expect(G, f"--left-primer L3b={v!r}", S + ["--left-primer", "L3b=" + v], 2, "is not a finite number")
    expect(G, f"--set L3b={v!r}", ["gait", "--set", "L3b=" + v], 2, "is not a finite number")
expect(G, "--left-primer dup", S + ["--left-primer", "L3b=10", "--left-primer", "L3b=11"], 2, "twice")
expect(G, "--right-primer dup", S + ["--right-primer", "L3b=10", "--right-primer", "L3b=11"], 2, "twice")
expect(G, "--set dup", ["gait", "--set", "L3b=10", "--set", "L3b=11"], 2, "twice")
expect(G, "--left-primer decimal ok", S + ["--left-primer", "L3b=1e1"], 0)
for cmd, abbrev in [("gait", "--samp"), ("gait", "--freq"), ("gait", "--mech"), ("simulate", "--dur"), ("simulate", "--contr"),
                    ("simulate", "--left"), ("sensitivity", "--samp"), ("sensitivity", "--no-linear"), ("sensitivity", "--sit")]:
    expect(G, f"{cmd} {abbrev}", [cmd, abbrev, "1", "--out", "o"], 2, "unrecognised option")
for cmd, opt in [("gait", "--out"), ("simulate", "--duration"), ("sensitivity", "--out")]:
    expect(G, f"{cmd} {opt} missing value", [cmd, opt], 2, f"the required argument for option '{opt}' is missing")
# ---- 6 size limits
G = "6 size limits"
expect(G, "gait --mechanism /dev/zero", ["gait", "--mechanism", "/dev/zero"], 2, "larger than 16 MiB")
expect(G, "simulate --plant /dev/zero", S + ["--plant", "/dev/zero"], 2, "larger than 16 MiB")
expect(G, "sensitivity --mechanism /dev/zero", SEN + ["--mechanism", "/dev/zero", "--out", "o"], 2, "larger than 16 MiB")
d = fresh(); open(d + "/big.yaml", "w").write("#" * (17 << 20))
expect(G, "17 MiB mechanism", ["gait", "--mechanism", "big.yaml"], 2, "larger than 16 MiB", cwd=d)
d = fresh()
params = "\n".join(f"  p{i}: {{value: 1, unit: mm}}" for i in range(20000))
open(d + "/many.yaml", "w").write("name: many\nparameters:\n" + params + "\n")
t0 = time.time(); rc, out, err = run(["gait", "--mechanism", "many.yaml"], d); dt = time.time() - t0
rec(G, f"20000-parameter mechanism loads fast ({dt:.2f} s)", rc == 2 and dt < 3, err[:100])
for v in ["10000000", "1000001"]:
    expect(G, f"gait --samples {v}", ["gait", "--samples", v], 2, "--samples = ")
for v in ["10000000", "100001"]:
    expect(G, f"sensitivity --samples {v}", SEN[:1] + ["--samples", v, "--out", "o"], 2, "--samples = ")
expect(G, "simulate 120 s decimation 1", ["simulate", "--duration", "120", "--decimation", "1"], 2, "trajectory rows")
expect(G, "simulate 101 s decimation 1", ["simulate", "--duration", "101", "--decimation", "1", "--out", "o"], 2, "trajectory rows")
expect(G, "simulate 120 s time-step 1e-6", ["simulate", "--duration", "120", "--time-step", "1e-6"], 2, "steps")
# ---- 7 messages
G = "7 messages"
d = fresh(); os.mkdir(d + "/dir")
expect(G, "directory as mechanism", ["gait", "--mechanism", "dir"], 2, "is a directory", cwd=d)
expect(G, "directory as plant", S + ["--plant", "dir"], 2, "is a directory", cwd=d)
d = fresh(); open(d + "/g.csv", "w").write("crank_deg,a\n" + "1,2\n" * 50000)
rc, out, err = run(["gait", "--mechanism", "g.csv"], d)
rec(G, "CSV as mechanism not echoed", rc == 2 and len(err) < 600, f"{len(err)} bytes")
rc, out, err = run(S + ["--plant", "g.csv"], d)
rec(G, "CSV as plant not echoed", rc == 2 and len(err) < 600, f"{len(err)} bytes")
d = fresh(); open(d + "/m.yaml", "w").write(mech.replace("lever_pin: [L2a, 0]", 'lever_pin: [L2a, "L2a * sqrt(0 - 1)"]'))
expect(G, "NaN expression blamed on line:col", ["gait", "--mechanism", "m.yaml"], 2, "m.yaml:64:50", cwd=d)
for args in (S + ["--controller", "pd", "--pd-site", "L9"], S + ["--time-step", "0.01"], S + ["--decimation", "0"],
             S + ["--forward-speed", "-1"], S + ["--controller", "pd", "--pd-kd", "-1"]):
    rc, out, err = run(args, fresh())
    rec(G, f"no internal type name: {' '.join(args[5:])}", rc == 2 and "Options" not in err and "Parameters" not in err, err[:120])
rc, out, err = run(["simulate", "--help"], fresh())
rec(G, "simulate --help time step range true", "(0, 0.005]" in out and "0.01]" not in out)
expect(G, "simulate --time-step 0.005 accepted", S + ["--time-step", "0.005"], 0)
expect(G, "simulate --time-step 0.0051 rejected", S + ["--time-step", "0.0051"], 2, "--time-step")
rc, out, err = run(["--version"], fresh())
rec(G, "primer --version", rc == 0 and out.startswith("primer 0."))
# ---- summary
total = [0, 0, 0]
for g in sorted(results):
    rs = results[g]; right = sum(1 for r in rs if r[1])
    print(f"{g:40s} tried {len(rs):3d} right {right:3d} wrong {len(rs) - right:3d}")
    for n, ok, det in rs:
        if not ok: print("   WRONG:", n, det)
    total[0] += len(rs); total[1] += right
print(f"{'total':40s} tried {total[0]:3d} right {total[1]:3d} wrong {total[0] - total[1]:3d}")
sys.exit(0 if total[0] == total[1] else 1)
