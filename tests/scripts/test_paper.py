"""Tests of experiments/scripts/paper.sh and paper_md.py: the smoke budget end to end (every
table and figure file of both cities, paper.md, a rerun that skips everything), the Slurm
submission chain against a recording stand-in for sbatch, and bad usage. Needs the tsrl build
(TSRL_BUILD, default <source>/build) and Debian's python3 with matplotlib (else it skips).
Run: TSRL_BUILD=build /usr/bin/python3 -m unittest -v tests/scripts/test_paper.py"""

import importlib.util
import os
import re
import shutil
import stat
import subprocess
import tempfile
import time
import unittest

SOURCE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PAPER_SH = os.path.join(SOURCE, "experiments", "scripts", "paper.sh")
PAPER_MD = os.path.join(SOURCE, "experiments", "scripts", "paper_md.py")
BUILD = os.environ.get("TSRL_BUILD", os.path.join(SOURCE, "build"))
HAVE_MATPLOTLIB = importlib.util.find_spec("matplotlib") is not None
HAVE_TSRL = os.access(os.path.join(BUILD, "tsrl"), os.X_OK)
CITIES = ("hangzhou", "shanghai")
SMOKE = dict(os.environ, TSRL_PAPER_BUDGET="smoke", PYTHONDONTWRITEBYTECODE="1")
# What a complete run writes, per city and once: the table CSVs and the figures (stems).
CITY_TABLES = ["table2/{c}/eval/full/summary.csv", "table2/{c}/eval/speed/summary.csv",
               "table2/{c}/eval/table2/summary.csv", "table2/{c}/eval/traced/summary.csv",
               "ablate/{c}/ablation.csv", "ablate/{c}/runtime.csv",
               "sweeps/lambda_shape-{c}/sweep.csv", "sweeps/k-{c}/sweep.csv",
               "sweeps/regime-{c}/sweep.csv", "sweeps/headroom-{c}/sweep.csv"]
FIGURES = ["table2_profit", "table2_latency", "speed_profit", "ablation", "table3_runtime",
           "low_curve_overlay", "tsrl_curve_overlay", "{c}_table2_breakdown",
           "{c}_speed_breakdown", "sweep_lambda_shape-{c}_reward-lambda_shape_profit",
           "sweep_k-{c}_sim-K_delta", "sweep_regime-{c}_sensing-count_profit",
           "case_study_table2_{c}_eval_trace"]


def paper(*args, env=SMOKE, timeout=600):
    return subprocess.run(["bash", PAPER_SH, "--build", BUILD, *args], capture_output=True,
                          text=True, env=env, timeout=timeout, cwd=SOURCE)


def rows(path):
    with open(path) as f:
        return [line for line in f.read().splitlines() if line]


def three_run_table2(out, budget, tsrl_row):
    """A paper.sh folder by hand: Hangzhou's Table 2 summary with SFG and one TSRL row over
    training seeds 0, 1, 2."""
    with open(os.path.join(out, "paper.yaml"), "w") as f:
        f.write(f"budget: {budget}\ncities: hangzhou\ntrain_seeds: 0,1,2\n")
    summary = os.path.join(out, "table2", "hangzhou", "eval", "full", "summary.csv")
    os.makedirs(os.path.dirname(summary))
    with open(summary, "w") as f:
        f.write("city,method,uavs,profit_mean,delta_vs_best_baseline,delta_ci_low,"
                "delta_ci_high,decision_ms,runs,p_improve,train_share\n"
                f"hangzhou,SFG,20,100000,,,,0.1,1,,\n{tsrl_row}\n")


@unittest.skipUnless(HAVE_TSRL, f"no tsrl binary in {BUILD}")
@unittest.skipUnless(HAVE_MATPLOTLIB, "Debian's python3-matplotlib is not installed")
class PaperSmokeTest(unittest.TestCase):
    """One smoke run of the whole chain (both cities, two cells at a time), shared by the tests."""

    @classmethod
    def setUpClass(cls):
        cls.temporary = tempfile.TemporaryDirectory()
        # a space, a quote, a dollar and glob brackets in the path
        cls.out = os.path.join(cls.temporary.name, "paper smoke it's $HOME [x]")
        started = time.monotonic()
        cls.run_result = paper("--out", cls.out, "--jobs", "2")
        cls.seconds = time.monotonic() - started

    @classmethod
    def tearDownClass(cls):
        cls.temporary.cleanup()

    def path(self, relative):
        return os.path.join(self.out, relative)

    def test_every_table_and_figure_is_written(self):
        self.assertEqual(self.run_result.returncode, 0, self.run_result.stderr[-3000:])
        for city in CITIES:
            for table in CITY_TABLES:
                path = self.path(table.format(c=city))
                self.assertTrue(os.path.isfile(path), path)
                self.assertGreater(len(rows(path)), 1, f"{path} has no rows")
            for stem in FIGURES:
                for extension in (".pdf", ".png"):
                    figure = self.path(os.path.join("figures", stem.format(c=city) + extension))
                    self.assertTrue(os.path.isfile(figure), figure)
                    self.assertGreater(os.path.getsize(figure), 1000, figure)

    def test_study_cells_with_table2s_config_reuse_its_tsrl(self):
        for city in CITIES:
            model = self.path(f"table2/{city}/runs/tsrl")
            for sweep, default_cell in (("lambda_shape", 1), ("k", 2)):  # 2.0e-4, K = 5
                for cell in range(4):
                    train_high = self.path(f"sweeps/{sweep}-{city}/cell-{cell:04d}/train-high")
                    if cell == default_cell:
                        self.assertEqual(os.readlink(train_high), model)
                    else:
                        self.assertFalse(os.path.islink(train_high), train_high)
                        self.assertTrue(os.path.isfile(os.path.join(train_high, "policy.bin")))

    def test_table2_has_every_method_at_both_speeds(self):
        for city in CITIES:
            labels = {line.split(",")[2] for line in
                      rows(self.path(f"table2/{city}/eval/full/summary.csv"))[1:]}
            for method in ("Random", "SFG", "DFG"):
                self.assertLessEqual({method, method + "+learned"}, labels)
            for method in ("SMORE", "D2SN", "DECO", "DyPS", "TSRL"):
                self.assertLessEqual({method, method + "+max"}, labels)
            variants = {line.split(",")[1] for line in
                        rows(self.path(f"ablate/{city}/ablation.csv"))[1:]}
            self.assertEqual(variants, {"TSRL", "w/o SD", "w/o SR", "w/o VS"})

    def test_paper_md_gathers_every_table(self):
        with open(self.path("paper.md")) as f:
            text = f.read()
        self.assertNotIn("missing", text.lower())
        self.assertIn("These are smoke budgets", text)
        for city in CITIES:
            for heading in ("Table 2", "The velocity controllers under SFG", "Ablation",
                            "λ_shape study", "K study", "Regime map"):
                self.assertIn(f"### {heading}", text)
                self.assertRegex(text, rf"### {re.escape(heading)}[^\n]*{city}")
        # Table 2's TSRL line at 20 UAVs is its summary.csv's mean, in 10^4 cents.
        summary = rows(self.path("table2/hangzhou/eval/full/summary.csv"))
        header = summary[0].split(",")
        tsrl = next(line.split(",") for line in summary[1:]
                    if line.split(",")[2] == "TSRL" and line.split(",")[3] == "20")
        mean = float(tsrl[header.index("profit_mean")]) / 1e4
        self.assertIn(f"| TSRL | {mean:.2f} ", text)
        self.assertIn("](figures/ablation.png)", text)

    def test_readme_block_is_replaced_by_the_tables_that_exist(self):
        with tempfile.TemporaryDirectory() as scratch:
            out = os.path.join(scratch, "out")
            shutil.copytree(self.out, out, ignore=shutil.ignore_patterns("figures", "logs"))
            os.remove(os.path.join(out, "ablate", "hangzhou", "ablation.csv"))
            readme = os.path.join(scratch, "README.md")
            with open(readme, "w") as f:
                f.write("# tsrl\n\n## Results\n\n<!-- paper.md: begin (generated by "
                        "experiments/scripts/paper_md.py; do not edit) -->\nold typed table\n"
                        "<!-- paper.md: end -->\n\n## After\nkept\n")
            result = subprocess.run(["/usr/bin/python3", PAPER_MD, out, "--readme", readme],
                                    capture_output=True, text=True)
            self.assertEqual(result.returncode, 1, result.stderr)  # a table is missing
            with open(readme) as f:
                text = f.read()
        self.assertNotIn("old typed table", text)
        self.assertTrue(text.startswith("# tsrl\n\n## Results\n"))
        self.assertTrue(text.endswith("<!-- paper.md: end -->\n\n## After\nkept\n"))
        self.assertIn("#### Table 2: every method, fleet sizes, two speed controllers (shanghai)",
                      text)
        self.assertIn("#### Ablation (shanghai)", text)
        self.assertNotIn("#### Ablation (hangzhou)", text)
        self.assertIn("Not in the run that wrote this paper.md (it is incomplete, or ran fewer "
                      "--studies or --cities): Ablation (hangzhou)", text)
        self.assertIn("#### K study (hangzhou", text)
        self.assertIn("#### Regime map (shanghai", text)
        self.assertIn("## Where the time went", text)
        # The heuristics under each controller stay in paper.md.
        self.assertNotIn("The heuristics and TSRL with each speed controller", text)

    def test_timing_covers_every_task(self):
        tasks = sorted(name[:-3] for name in os.listdir(self.path("tasks")))
        timed = {}
        for line in rows(self.path("timing.tsv")):
            task, start, seconds, status = line.split("\t")
            timed[task] = int(status)
            self.assertGreaterEqual(float(seconds), 0)
        self.assertEqual(sorted(timed), tasks)
        self.assertEqual(set(timed.values()), {0})
        self.assertEqual(sorted(os.listdir(self.path("done"))), tasks)
        # The invocation that ran everything is in sessions.tsv and counted in paper.md.
        first = rows(self.path("sessions.tsv"))[0].split("\t")
        self.assertEqual((first[2], first[3]), (str(len(tasks)), "done"))
        with open(self.path("paper.md")) as f:
            self.assertRegex(f.read(), r"paper.sh ran [0-9.]+ min of wall time in 1 invocation: "
                                       r"[0-9.]+ min running \(it wrote this paper.md\)")

    def test_wall_time_adds_up_the_invocations(self):
        with tempfile.TemporaryDirectory() as scratch:
            out = os.path.join(scratch, "out")
            shutil.copytree(self.out, out, ignore=shutil.ignore_patterns("figures", "logs"))
            with open(os.path.join(out, "sessions.tsv"), "w") as f:
                f.write("1797700000\t60\t3\tstopped by SIGTERM\n1797800000\t120\t9\tdone\n")
            env = {k: v for k, v in os.environ.items() if k != "TSRL_PAPER_SESSION_START"}
            result = subprocess.run(["/usr/bin/python3", PAPER_MD, out], capture_output=True,
                                    text=True, env=env)
            self.assertEqual(result.returncode, 0, result.stderr)
            with open(os.path.join(out, "paper.md")) as f:
                text = f.read()
        self.assertIn("paper.sh ran 3.0 min of wall time in 2 invocations (1 stopped by a signal "
                      "and resumed): 1.0 min stopped by SIGTERM, 2.0 min done.", text)

    def test_rerun_skips_what_is_complete_and_keeps_the_tables(self):
        before = os.path.getmtime(self.path("table2/hangzhou/eval/full/summary.csv"))
        again = paper("--out", self.out, timeout=120)
        self.assertEqual(again.returncode, 0, again.stderr)
        self.assertRegex(again.stderr, r"\d+ tasks, 0 to run")
        self.assertEqual(before, os.path.getmtime(self.path("table2/hangzhou/eval/full/summary.csv")))



class StubTestCase(unittest.TestCase):
    """paper.sh over tests/scripts/stub_tsrl.sh instead of tsrl: the graph, the Slurm chain and
    the usage checks, in seconds and without a build."""

    def setUp(self):
        self.temporary = tempfile.TemporaryDirectory()
        self.addCleanup(self.temporary.cleanup)
        root = self.temporary.name
        self.build = os.path.join(root, "build")
        os.makedirs(self.build)
        shutil.copy(os.path.join(os.path.dirname(__file__), "stub_tsrl.sh"),
                    os.path.join(self.build, "tsrl"))
        bin_dir = os.path.join(root, "bin")
        os.makedirs(bin_dir)
        self.calls = os.path.join(root, "sbatch-calls.txt")
        fake = os.path.join(bin_dir, "sbatch")
        with open(fake, "w") as f:
            f.write("#!/bin/bash\n"
                    f"echo \"$*\" >> {self.calls}\n"
                    f"n=$(wc -l < {self.calls})\n"
                    "echo \"$((1000 + n));cluster\"\n")
        os.chmod(fake, os.stat(fake).st_mode | stat.S_IEXEC)
        self.stub_log = os.path.join(root, "stub.log")
        self.env = dict(SMOKE, PATH=bin_dir + os.pathsep + os.environ["PATH"],
                        STUB_LOG=self.stub_log)
        self.out = os.path.join(root, "paper")

    def paper(self, *args, env=None, timeout=120):
        return subprocess.run(["bash", PAPER_SH, "--build", self.build, *args],
                              capture_output=True, text=True, env=env or self.env,
                              timeout=timeout, cwd=SOURCE)

    def tasks(self):
        return sorted(n[:-3] for n in os.listdir(os.path.join(self.out, "tasks"))
                      if n.endswith(".sh"))

    def done(self):
        folder = os.path.join(self.out, "done")
        return set(os.listdir(folder)) if os.path.isdir(folder) else set()

    def deps(self, task):
        with open(os.path.join(self.out, "tasks", task + ".sh")) as f:
            after = re.search(r"after: ([^)]*)\)", f.read()).group(1)
        return [] if after == "nothing" else after.split()


class PaperSlurmTest(StubTestCase):
    def submissions(self):
        calls = []
        for line in rows(self.calls):
            words = line.split()
            dependency = next((w for w in words if w.startswith("--dependency=")), "")
            calls.append((words[-1], dependency.replace("--dependency=afterok:", "")))
        return calls

    def test_one_array_per_study_and_depth_chained_by_afterok(self):
        result = self.paper("--out", self.out, "--slurm", "--partition", "short",
                            "--sbatch-arg", "--account=lab")
        self.assertEqual(result.returncode, 0, result.stderr)
        calls = self.submissions()
        job_of = {script: str(1001 + i) for i, (script, _) in enumerate(calls)}
        array_of_task = {}
        for script, dependency in calls:
            with open(script) as f:
                text = f.read()
            ids = re.search(r"^ids=\((.*)\)$", text, re.M).group(1).split()
            self.assertIn(f"#SBATCH --array=0-{len(ids) - 1}\n", text)
            for task in ids:
                self.assertNotIn(task, array_of_task, "a task in two arrays")
                array_of_task[task] = job_of[script]
        self.assertEqual(sorted(array_of_task), self.tasks())
        # Every task's array waits for the arrays of every task it needs, and only for those.
        for script, dependency in calls:
            with open(script) as f:
                ids = re.search(r"^ids=\((.*)\)$", f.read(), re.M).group(1).split()
            needed = {array_of_task[d] for task in ids for d in self.deps(task)}
            self.assertEqual(set(filter(None, dependency.split(":"))), needed, script)
        with open(self.calls) as f:
            text = f.read()
        self.assertIn("--partition=short", text)
        self.assertIn("--account=lab", text)
        self.assertIn("--kill-on-invalid-dep=yes", text)
        with open(os.path.join(self.out, "slurm", "jobs")) as f:
            self.assertEqual(f.read().split(), [str(1001 + i) for i in range(len(calls))])

    def test_done_tasks_are_not_submitted_again(self):
        first = self.paper("--out", self.out, "--slurm", "--dry-run")
        self.assertEqual(first.returncode, 0, first.stderr)
        self.assertFalse(os.path.exists(self.calls), "--dry-run must not call sbatch")
        all_arrays = len(first.stdout.splitlines())
        os.makedirs(os.path.join(self.out, "done"), exist_ok=True)
        for city in CITIES:
            open(os.path.join(self.out, "done", f"{city}-data"), "w").close()
        second = self.paper("--out", self.out, "--slurm", "--dry-run")
        self.assertEqual(second.returncode, 0, second.stderr)
        self.assertEqual(len(second.stdout.splitlines()), all_arrays - 1)  # the data array
        self.assertNotIn("-data.sbatch", second.stdout)
        for task in self.tasks():
            open(os.path.join(self.out, "done", task), "w").close()
        third = self.paper("--out", self.out, "--slurm")
        self.assertEqual(third.returncode, 0, third.stderr)
        self.assertIn("every task is done", third.stderr)
        self.assertFalse(os.path.exists(self.calls))

    def test_an_sbatch_option_the_scripts_set_is_refused_in_any_spelling(self):
        # sbatch takes unique prefixes: --arr is --array.
        for arg, own in (("--arr=0-999", "array"), ("--out=/etc/x", "output"),
                         ("--dep=afterany:1", "dependency"), ("--kill-on=no", "kill-on-invalid-dep"),
                         ("--array=0-1", "array"), ("--job=x", "job-name"), ("--c=4", None)):
            result = self.paper("--out", self.out, "--slurm", "--sbatch-arg", arg, timeout=60)
            self.assertEqual(result.returncode, 2, arg)
            self.assertIn(f"--sbatch-arg {arg}", result.stderr)
            if own:
                self.assertIn(f"--{own}", result.stderr)
        self.assertFalse(os.path.exists(self.calls))
        self.assertEqual(self.paper("--out", self.out, "--slurm", "--dry-run", "--sbatch-arg",
                                    "--account=lab").returncode, 0)

    def test_a_path_slurm_cannot_hold_is_refused(self):
        result = self.paper("--out", os.path.join(self.temporary.name, "50% done"), "--slurm")
        self.assertEqual(result.returncode, 2)
        self.assertIn("--slurm needs plain paths", result.stderr)


class PaperGraphTest(StubTestCase):
    def test_a_failed_task_stops_only_what_needs_it(self):
        env = dict(self.env, STUB_FAIL="train-high --method smore .*/hangzhou/")
        result = self.paper("--out", self.out, "--jobs", "2", env=env)
        self.assertEqual(result.returncode, 1, result.stderr)
        self.assertIn("FAILED hangzhou-train-smore (exit 1)", result.stderr)
        self.assertIn(os.path.join(self.out, "logs", "hangzhou-train-smore.log"), result.stderr)
        done = self.done()
        for blocked in ("hangzhou-train-smore", "hangzhou-eval-full", "figures", "paper-md"):
            self.assertNotIn(blocked, done)
        for independent in ("hangzhou-eval-table2", "hangzhou-ablate-collect",
                            "shanghai-eval-full", "hangzhou-k-collect"):
            self.assertIn(independent, done)
        # No task started before the tasks it needs were done: the stub's log is in start order.
        with open(self.stub_log) as f:
            started = f.read()
        self.assertLess(started.index("train-low"), started.index("train-high"))
        # The rerun runs only what is left (the failed task and what needs it); paper.md then
        # fails, as it should, on the tables the stand-in never wrote.
        again = self.paper("--out", self.out, "--jobs", "2")
        left = len(self.tasks()) - len(done)
        self.assertIn(f"{left} to run", again.stderr)
        self.assertIn("FAILED paper-md", again.stderr)
        self.assertEqual(self.done(), set(self.tasks()) - {"paper-md"})

    def test_sigterm_stops_the_running_tasks_and_says_so(self):
        self.check_a_signal_stops_the_running_tasks(15, "TERM", 143)

    def test_sighup_stops_the_running_tasks_as_sigterm_does(self):
        # A closed terminal or ssh session: paper.sh passes SIGHUP on, as it does SIGTERM.
        self.check_a_signal_stops_the_running_tasks(1, "HUP", 129)

    def check_a_signal_stops_the_running_tasks(self, number, name, status):
        env = dict(self.env, STUB_SLOW="train-low", STUB_SLEEP="60")
        process = subprocess.Popen(["bash", PAPER_SH, "--build", self.build, "--out", self.out,
                                    "--jobs", "2"], stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True, env=env, cwd=SOURCE,
                                   start_new_session=True)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if os.path.exists(self.stub_log) and rows(self.stub_log).__str__().count("train-low") == 2:
                break
            time.sleep(0.1)
        time.sleep(0.5)
        started = time.monotonic()
        process.send_signal(number)
        _, stderr = process.communicate(timeout=30)
        self.assertLess(time.monotonic() - started, 10)
        self.assertEqual(process.returncode, status, stderr)
        self.assertIn(f"{name}: stopping the running tasks", stderr)
        with open(self.stub_log) as f:
            self.assertEqual(f.read().count(f"got {name}"), 2)  # each tsrl once
        statuses = {line.split("\t")[0]: line.split("\t")[3]
                    for line in rows(os.path.join(self.out, "timing.tsv"))}
        self.assertEqual(statuses["hangzhou-low"], str(status))
        self.assertNotIn("hangzhou-low", self.done())
        session = rows(os.path.join(self.out, "sessions.tsv"))
        self.assertEqual(len(session), 1)
        self.assertEqual(session[0].split("\t")[3], f"stopped by SIG{name}")

    def test_an_invocation_killed_without_a_word_is_recorded_by_the_next(self):
        # SIGKILL (or a lost machine) gives paper.sh no chance to record itself; what it left
        # in session.running lets the next invocation count it.
        env = dict(self.env, STUB_SLOW="train-low", STUB_SLEEP="60", STUB_PROGRESS="1")
        process = subprocess.Popen(["bash", PAPER_SH, "--build", self.build, "--out", self.out,
                                    "--jobs", "2"], stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL, env=env, cwd=SOURCE,
                                   start_new_session=True)
        self.addCleanup(subprocess.run, ["pkill", "-KILL", "-s", str(process.pid)])
        marker = os.path.join(self.out, "session.running")
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if os.path.exists(marker) and rows(marker) and rows(marker)[0].split("\t")[1] != "0":
                break
            time.sleep(0.1)
        self.assertTrue(os.path.exists(marker), "paper.sh wrote no session.running")
        time.sleep(2.5)  # the slow training's progress lines reach its log after the marker
        # Every task too, until none is left (one may start while pkill reads the process
        # list); a task still alive would hold the folder's lock, as it should. paper.sh is
        # reaped first: as a zombie it would match pkill for ever.
        subprocess.run(["pkill", "-KILL", "-s", str(process.pid)], check=False)
        process.wait(timeout=10)
        deadline = time.monotonic() + 30
        while (subprocess.run(["pkill", "-KILL", "-s", str(process.pid)]).returncode == 0
               and time.monotonic() < deadline):
            time.sleep(0.05)
        self.assertFalse(os.path.exists(os.path.join(self.out, "sessions.tsv")))
        timing_before = rows(self.timing())
        # Read after the kill: tasks may have finished before it landed.
        start, ran, marked = rows(marker)[0].split("\t")
        logs = [os.path.join(folder, name) for folder, _, names in os.walk(self.out)
                for name in names if name.endswith(".log") or name == "log.txt"]
        last_log = max(int(os.stat(path).st_mtime) for path in logs)
        self.assertGreater(last_log, int(marked))  # so the wall time below is the log's
        again = self.paper("--out", self.out, "--jobs", "2")
        self.assertTrue(os.path.exists(os.path.join(self.out, "sessions.tsv")), again.stderr)
        sessions = [line.split("\t") for line in rows(os.path.join(self.out, "sessions.tsv"))]
        self.assertEqual(len(sessions), 2, again.stderr)
        self.assertEqual(sessions[0][0], start)
        # A task may have finished (timing.tsv) just before the kill, before paper.sh counted it.
        self.assertEqual(sessions[0][2], str(max(int(ran), len(timing_before))))
        self.assertEqual(int(sessions[0][1]), last_log - int(start))  # its last sign of life
        self.assertTrue(sessions[0][3].startswith("killed"), sessions[0])
        self.assertNotEqual(sessions[1][3][:6], "killed")
        self.assertFalse(os.path.exists(marker))
        with open(os.path.join(self.out, "paper.md")) as f:
            self.assertIn("in 2 invocations (1 killed and resumed): ", f.read())


    def test_tasks_that_outlive_a_killed_paper_sh_are_counted_in_its_session(self):
        # SIGKILL to paper.sh alone (the OOM killer, kill -9): its tasks are process groups of
        # their own and finish; the next invocation counts them in the killed one's line.
        env = dict(self.env, STUB_SLOW="train-low", STUB_SLEEP="3")
        process = subprocess.Popen(["bash", PAPER_SH, "--build", self.build, "--out", self.out,
                                    "--jobs", "2"], stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL, env=env, cwd=SOURCE,
                                   start_new_session=True)
        self.addCleanup(subprocess.run, ["pkill", "-KILL", "-s", str(process.pid)])
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if os.path.exists(self.stub_log) and "\n".join(rows(self.stub_log)).count(
                    "train-low") == 2:
                break
            time.sleep(0.05)
        process.kill()
        process.wait(timeout=10)
        marker = os.path.join(self.out, "session.running")
        counted = int(rows(marker)[0].split("\t")[1])
        # The two trainings finish, then release the folder's lock.
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and subprocess.run(
                ["flock", "-n", os.path.join(self.out, ".lock"), "true"]).returncode != 0:
            time.sleep(0.1)
        finished = rows(self.timing())
        self.assertEqual(sum(line.startswith(f"{c}-low\t") for line in finished
                             for c in CITIES), 2, finished)
        self.assertGreater(len(finished), counted)  # paper.sh never saw the last two end
        again = self.paper("--out", self.out, "--jobs", "2")
        sessions = [line.split("\t") for line in rows(os.path.join(self.out, "sessions.tsv"))]
        self.assertTrue(sessions[0][3].startswith("killed"), sessions)
        self.assertEqual(sessions[0][2], str(len(finished)), again.stderr)

    def timing(self):
        return os.path.join(self.out, "timing.tsv")


class PaperStudiesTest(StubTestCase):
    """--studies: Table 2 alone, or with some studies, and more studies later in the same folder."""

    def test_table2_alone_then_one_study_more(self):
        result = self.paper("--out", self.out, "--jobs", "2", "--studies", "none")
        tasks = set(self.tasks())
        for city in CITIES:
            self.assertIn(f"{city}-eval-full", tasks)
            for study in ("ablate", "lambda_shape", "k", "regime"):
                self.assertFalse([t for t in tasks if t.startswith(f"{city}-{study}-")], study)
        self.assertEqual(sorted(self.deps("figures")),
                         sorted(f"{c}-eval-{e}" for c in CITIES
                                for e in ("speed", "table2", "full", "traced")))
        # Every task but paper-md ran (it fails on the tables the stand-in never wrote).
        self.assertIn("FAILED paper-md", result.stderr)
        self.assertEqual(self.done(), tasks - {"paper-md"})
        # The same folder with the K study: only its tasks (and the report) run.
        again = self.paper("--out", self.out, "--jobs", "2", "--studies", "k")
        new = set(self.tasks()) - tasks
        self.assertEqual({t.split("-")[1] for t in new}, {"k"})
        self.assertIn(f"{len(new) + 2} to run", again.stderr)  # and figures, paper-md
        self.assertIn("hangzhou-k-collect", self.deps("figures"))
        self.assertNotIn("hangzhou-lambda_shape-collect", self.deps("figures"))
        # A --dry-run on the complete folder with one more study plans it and the report, and
        # leaves the done marks alone.
        done = self.done()
        plan = self.paper("--out", self.out, "--slurm", "--dry-run", "--studies", "k,ablate")
        self.assertEqual(plan.returncode, 0, plan.stderr)
        self.assertEqual(self.done(), done)
        self.assertIn("-ablate.sbatch", plan.stdout)
        self.assertIn("-report.sbatch", plan.stdout)
        self.assertNotIn("-k.sbatch", plan.stdout)

    def test_paper_md_tells_a_study_not_asked_for_from_a_missing_table(self):
        with tempfile.TemporaryDirectory() as out:
            three_run_table2(out, "default",
                             "hangzhou,TSRL,20,99000,-0.01,-0.03,0.01,0.2,3,0.4,0.7")
            result = subprocess.run(["/usr/bin/python3", PAPER_MD, out, "--studies", "k"],
                                    capture_output=True, text=True)
            self.assertEqual(result.returncode, 1, result.stderr)  # eval/speed is missing
            with open(os.path.join(out, "paper.md")) as f:
                text = f.read()
            missing = text[text.index("## Missing"):]
            self.assertIn("*not run: `ablate/hangzhou/ablation.csv` (paper.sh --studies left out "
                          "ablate)*", text)
            self.assertNotIn("ablate/hangzhou", missing)
            self.assertIn("sweeps/k-hangzhou/sweep.csv", missing)  # asked for, not there
            self.assertIn("| w/o VS is the worst ablation in Hangzhou |  | not decided: not run "
                          "(--studies) |", text)
            self.assertIn("| sim.K = 5 gives TSRL its best profit (Hangzhou) |  | not decided: its table "
                          "is missing |", text)
            bad = subprocess.run(["/usr/bin/python3", PAPER_MD, out, "--studies", "table3"],
                                 capture_output=True, text=True)
            self.assertEqual(bad.returncode, 2)
            self.assertIn("--studies 'table3'", bad.stderr)


    def test_paper_md_tells_a_city_not_asked_for_from_a_missing_table(self):
        # A folder of both cities whose last run was --cities hangzhou: Shanghai's tables were
        # not asked for, Hangzhou's were (its Table 2 is here, its ablation and K study not).
        with tempfile.TemporaryDirectory() as out:
            three_run_table2(out, "default",
                             "hangzhou,TSRL,20,99000,-0.01,-0.03,0.01,0.2,3,0.4,0.7")
            with open(os.path.join(out, "paper.yaml"), "w") as f:
                f.write("budget: default\ncities: hangzhou shanghai\ntrain_seeds: 0,1,2\n")

            def paper_md(*args):
                result = subprocess.run(["/usr/bin/python3", PAPER_MD, out, *args],
                                        capture_output=True, text=True)
                text = ""
                if os.path.exists(os.path.join(out, "paper.md")):
                    with open(os.path.join(out, "paper.md")) as f:
                        text = f.read()
                return result, text

            # Hangzhou's speed and heuristics tables, so that its Table 2 is complete.
            full = os.path.join(out, "table2", "hangzhou", "eval", "full", "summary.csv")
            for table in ("speed", "table2"):
                os.makedirs(os.path.join(out, "table2", "hangzhou", "eval", table))
                shutil.copy(full, os.path.join(out, "table2", "hangzhou", "eval", table))
            result, text = paper_md("--studies", "ablate,k", "--cities", "hangzhou")
            self.assertEqual(result.returncode, 1, result.stderr)
            missing = text[text.index("## Missing"):]
            # Hangzhou's ablation and K study were asked for and are not there; nothing else is
            # missing.
            self.assertEqual(re.findall(r"(?m)^- `(.*)`$", missing),
                             ["ablate/hangzhou/ablation.csv", "ablate/hangzhou/runtime.csv",
                              "sweeps/k-hangzhou/sweep.csv"])
            for table, why in (("ablate/shanghai/ablation.csv", "--cities left out shanghai"),
                               ("sweeps/k-shanghai/sweep.csv", "--cities left out shanghai"),
                               ("table2/shanghai/eval/full/summary.csv",
                                "--cities left out shanghai"),
                               ("sweeps/lambda_shape-hangzhou/sweep.csv",
                                "--studies left out lambda_shape")):
                self.assertIn(f"*not run: `{table}` (paper.sh {why})*", text)
            self.assertIn("| w/o VS is the worst ablation in Shanghai |  | not decided: not run "
                          "(--cities) |", text)
            self.assertIn("| w/o VS is the worst ablation in Hangzhou |  | not decided: its table "
                          "is missing |", text)
            # Everything this run was asked for is there: exit 0.
            result, text = paper_md("--studies", "none", "--cities", "hangzhou")
            self.assertEqual(result.returncode, 0, result.stderr)
            self.assertNotIn("## Missing", text)
            # Asked for every city, the same folder is missing Shanghai's tables.
            result, text = paper_md("--studies", "none")
            self.assertEqual(result.returncode, 1, result.stderr)
            self.assertIn("table2/shanghai/eval/full/summary.csv", text[text.index("## Missing"):])
            # Comma-separated names of the folder's cities, and nothing else (exit 2).
            for cities, message in (("hangzhou shanghai", "separated by commas"),
                                    ("hangzou", "'hangzou', which is not a city of")):
                if os.path.exists(os.path.join(out, "paper.md")):
                    os.remove(os.path.join(out, "paper.md"))
                result, text = paper_md("--cities", cities)
                self.assertEqual(result.returncode, 2, cities)
                self.assertIn(message, result.stderr)
                self.assertEqual(text, "")

    def test_bad_studies_exit_2(self):
        for studies, message in (("table3", "no study 'table3'"), ("ablate k", "commas"),
                                 ("ablate,,k", "commas"), ("", "--studies needs names")):
            result = self.paper("--out", self.out, "--studies", studies, timeout=60)
            self.assertEqual(result.returncode, 2, studies)
            self.assertIn(message, result.stderr)


class PaperTrainSeedsTest(StubTestCase):
    """TSRL_TRAIN_SEEDS and TSRL_TRAIN_SCRATCH: a training task per run, and every table that
    flies a learned method flies all its runs (docs/running.md §13, §14)."""

    def script(self, task):
        with open(os.path.join(self.out, "tasks", task + ".sh")) as f:
            return f.read()

    def test_every_learned_table_gets_every_run(self):
        env = dict(self.env, TSRL_TRAIN_SEEDS="0,1", TSRL_TRAIN_SCRATCH="1")
        result = self.paper("--out", self.out, "--slurm", "--dry-run", env=env)
        self.assertEqual(result.returncode, 0, result.stderr)
        tasks = self.tasks()
        runs = os.path.join(self.out, "table2", "hangzhou", "runs")
        for method in ("tsrl", "smore", "d2sn", "deco", "dyps"):
            self.assertNotIn(f"hangzhou-train-{method}", tasks)
            for seed in (0, 1):
                cloned = self.script(f"hangzhou-train-{method}-seed{seed}")
                self.assertIn(f"--method {method} --set high.train.seed={seed} --data ", cloned)
                self.assertIn(f"--resume --out {runs}/{method}/seed-{seed}", cloned)
                scratch = self.script(f"hangzhou-train-{method}-scratch-seed{seed}")
                self.assertIn("--set high.train.init=random", scratch)
                self.assertIn(f"{runs}/scratch/{method}/seed-{seed}", scratch)
        full = self.script("hangzhou-eval-full")
        self.assertIn(f"--models {runs} ", full)
        self.assertIn(f"--model {runs}/scratch/dyps/seed-1", full)
        self.assertEqual(len(self.deps("hangzhou-eval-full")), 5 * 2 * 2)
        table2 = self.script("hangzhou-eval-table2")
        self.assertIn(f"--model {runs}/tsrl/seed-0 --model {runs}/tsrl/seed-1", table2)
        self.assertIn("--train-seeds 0\\,1", self.script("hangzhou-ablate-prepare"))  # %q
        self.assertEqual(sorted(self.deps("hangzhou-ablate-prepare")),
                         ["hangzhou-train-tsrl-seed0", "hangzhou-train-tsrl-seed1"])
        # The studies run a copy of their spec with the seeds; a cell compares each seed's config.
        spec = os.path.join(self.out, "specs", "lambda_shape.yaml")
        self.assertTrue(rows(spec)[-1].startswith("train_seeds: [0, 1]"))
        self.assertIn(f"--spec {spec}", self.script("hangzhou-lambda_shape-prepare"))
        link = self.script("hangzhou-lambda_shape-1-link")
        self.assertIn(f"{runs}/tsrl {self.build}/tsrl", link)
        self.assertRegex(link, r" 0\\,1 reward\.lambda_shape=")
        self.assertEqual(sorted(self.deps("hangzhou-lambda_shape-1-link")),
                         ["hangzhou-lambda_shape-prepare", "hangzhou-train-tsrl-seed0",
                          "hangzhou-train-tsrl-seed1"])
        # Each training run of a study's cell is a task of its own, after the cell's link; the
        # cell's task evaluates the runs. The regime map's spec has no training seeds.
        folder = os.path.join(self.out, "sweeps", "lambda_shape-hangzhou")
        for seed in (0, 1):
            task = f"hangzhou-lambda_shape-1-seed{seed}"
            self.assertEqual(self.deps(task), ["hangzhou-lambda_shape-1-link"])
            self.assertIn(f"--out {folder} --cell 1 --train-seed {seed} -q \n", self.script(task))
        self.assertEqual(self.deps("hangzhou-lambda_shape-1"),
                         ["hangzhou-lambda_shape-1-seed0", "hangzhou-lambda_shape-1-seed1"])
        self.assertIn(f"--out {folder} --cell 1 -q \n", self.script("hangzhou-lambda_shape-1"))
        self.assertNotIn("hangzhou-regime-1-seed0", tasks)
        self.assertEqual(self.deps("hangzhou-regime-1"), ["hangzhou-regime-prepare"])
        # So is each training run of an ablation variant; cell 0 flies Table 2's TSRL runs.
        for cell in (1, 2):
            for seed in (0, 1):
                task = f"hangzhou-ablate-{cell}-seed{seed}"
                self.assertEqual(self.deps(task), ["hangzhou-ablate-prepare"])
                self.assertIn(f" --cell {cell} --train-seed {seed} -q \n", self.script(task))
            self.assertEqual(self.deps(f"hangzhou-ablate-{cell}"),
                             [f"hangzhou-ablate-{cell}-seed0", f"hangzhou-ablate-{cell}-seed1"])
        self.assertNotIn("hangzhou-ablate-0-seed0", tasks)
        self.assertEqual(self.deps("hangzhou-ablate-0"), ["hangzhou-ablate-prepare"])
        with open(os.path.join(self.out, "paper.yaml")) as f:
            self.assertIn("train_seeds: 0,1\nscratch: true", f.read())
        # The same folder with other training runs is another study.
        other = self.paper("--out", self.out, "--slurm", "--dry-run")
        self.assertEqual(other.returncode, 2)
        self.assertIn("holds a paper run with other settings", other.stderr)

    def test_paper_md_says_what_the_intervals_cover(self):
        with tempfile.TemporaryDirectory() as out:
            three_run_table2(out, "smoke",
                             "hangzhou,TSRL,20,103000,0.03,0.01,0.05,0.2,3,0.83,0.4")
            subprocess.run(["/usr/bin/python3", PAPER_MD, out], capture_output=True, text=True)
            with open(os.path.join(out, "paper.md")) as f:
                text = f.read()
            self.assertIn("training seeds 0,1,2", text)
            self.assertIn("+3.0 % [+1.0, +5.0]* (3 runs, P↑ 0.83, seed 40 %)", text)
            self.assertNotIn("one training run per learned method", text)
            # The claims: +3 % [+1, +5] cannot be the paper's 17-25 %; the rest has no table.
            claims = text[text.index("## The paper's claims"):]
            self.assertRegex(claims, r"TSRL beats every baseline in Hangzhou by 17%–25% \| "
                                     r"20 UAVs: \+3\.0 % [^|]*\| contradicted \|")
            self.assertIn("| w/o VS is the worst ablation in Hangzhou |  | not decided: its table "
                          "is missing | ablate/hangzhou/ablation.csv", claims)
            self.assertIn("| The learned controller saves energy (Hangzhou) |  | not decided",
                          claims)

    def test_best_value_claims_compare_tsrls_profit_with_the_base_cell(self):
        def k_study(out, rows_k1_k10, share=""):
            sweep = os.path.join(out, "sweeps", "k-hangzhou", "sweep.csv")
            for cell in range(3):
                os.makedirs(os.path.join(out, "sweeps", "k-hangzhou", f"cell-{cell:04d}"),
                            exist_ok=True)
            with open(sweep, "w") as f:
                f.write("cell,sim.K,city,method,uavs,profit_mean,delta_vs_best_baseline,"
                        "delta_ci_low,delta_ci_high,runs,base_cell,delta_vs_base_cell,"
                        "base_cell_ci_low,base_cell_ci_high,base_cell_p_improve,"
                        "base_cell_train_share\n")
                for cell, k, base, d in (("cell-0000", "1", "cell-0001", rows_k1_k10[0]),
                                         ("cell-0001", "5", "cell-0001", ",,"),
                                         ("cell-0002", "10", "cell-0001", rows_k1_k10[1])):
                    f.write(f"{cell},{k},hangzhou,SFG,20,100000,,,,1,{base},,,,,\n"
                            f"{cell},{k},hangzhou,TSRL,20,100000,-0.01,-0.02,0.0,3,{base},{d},"
                            f"0.4,{share}\n")

        def claim(out):
            subprocess.run(["/usr/bin/python3", PAPER_MD, out], capture_output=True, text=True)
            with open(os.path.join(out, "paper.md")) as f:
                text = f.read()
            line = [l for l in text.splitlines() if l.startswith("| sim.K = 5 gives TSRL")]
            self.assertEqual(len(line), 1, text)
            return line[0]

        with tempfile.TemporaryDirectory() as out:
            three_run_table2(out, "smoke", "hangzhou,TSRL,20,103000,0.03,0.01,0.05,0.2,3,0.8,0.4")
            # K = 1 significantly above K = 5: the paper's optimum is contradicted.
            k_study(out, ["0.012,0.005,0.019", "-0.02,-0.03,-0.01"])
            line = claim(out)
            self.assertIn("(Hangzhou, 20 UAVs; each other value's TSRL profit against it, paired)",
                          line)
            self.assertIn("sim.K = 1: +1.2 % [+0.5, +1.9]*; sim.K = 10: −2.0 % [−3.0, −1.0]*",
                          line)
            self.assertTrue(line.endswith("| contradicted | sweeps/k-hangzhou/sweep.csv |"), line)
            # The training seed's share of each Δ's variance, where sweep.csv has it.
            k_study(out, ["0.012,0.005,0.019", "-0.02,-0.03,-0.01"], share="0.25")
            self.assertIn("sim.K = 1: +1.2 % [+0.5, +1.9]* (seed 25 %); sim.K = 10: −2.0 % "
                          "[−3.0, −1.0]* (seed 25 %)", claim(out))
            # The study's table shows the same Δs as a column of its own.
            with open(os.path.join(out, "paper.md")) as f:
                text = f.read()
            self.assertIn("| Δ vs the best baseline | Δ vs sim.K = 5 (paired) |", text)
            self.assertIn("| 1 | TSRL | 20 | 10.00 | −1.0 % [−2.0, +0.0] (3 runs) | +1.2 % [+0.5, "
                          "+1.9]* (seed 25 %) |", text)
            self.assertIn("| 5 | TSRL | 20 | 10.00 | −1.0 % [−2.0, +0.0] (3 runs) | (itself) |",
                          text)
            # Both significantly below: reproduced; one interval across 0: not decided.
            k_study(out, ["-0.01,-0.015,-0.005", "-0.02,-0.03,-0.01"])
            self.assertIn("| reproduced |", claim(out))
            k_study(out, ["-0.01,-0.02,0.001", "-0.02,-0.03,-0.01"])
            self.assertIn("| not decided at this many runs |", claim(out))
            # Δs against another cell than K = 5's say nothing about K = 5.
            k_study(out, ["-0.01,-0.015,-0.005", "-0.02,-0.03,-0.01"])
            sweep = os.path.join(out, "sweeps", "k-hangzhou", "sweep.csv")
            with open(sweep) as f:
                text = f.read().replace(",cell-0001,", ",cell-0000,")
            with open(sweep, "w") as f:
                f.write(text)
            line = claim(out)
            self.assertIn("its base cell (the config's own value) is sim.K = 1, not sim.K = 5",
                          line)
            self.assertIn("not decided: its table is unreadable", line)
            # A study with a cell that is not in sweep.csv yet is not judged on the others.
            k_study(out, ["-0.01,-0.015,-0.005", "-0.02,-0.03,-0.01"])
            os.makedirs(os.path.join(out, "sweeps", "k-hangzhou", "cell-0003"))
            line = claim(out)
            self.assertIn("it has TSRL rows from 3 of the 4 cells", line)
            self.assertIn("not decided: its table is unreadable", line)

    def test_scratch_runs_added_later_redo_only_the_tables_that_fly_them(self):
        seeds = dict(self.env, TSRL_TRAIN_SEEDS="0,1")
        args = ("--out", self.out, "--cities", "hangzhou", "--studies", "none")
        first = self.paper(*args, env=seeds)
        self.assertIn("FAILED paper-md", first.stderr)  # the stand-in writes no tables
        cloned = self.done()
        # Empty marks, as an older paper.sh left them: eval/full still runs again after the
        # scratch runs it now flies. A --dry-run that adds them leaves paper.yaml alone.
        for task in cloned:
            open(os.path.join(self.out, "done", task), "w").close()
        with open(os.path.join(self.out, "paper.yaml")) as f:
            record = f.read()
        plan = self.paper(*args, "--slurm", "--dry-run", env=dict(seeds, TSRL_TRAIN_SCRATCH="1"))
        self.assertEqual(plan.returncode, 0, plan.stderr)
        with open(os.path.join(self.out, "paper.yaml")) as f:
            self.assertEqual(f.read(), record)
        again = self.paper(*args, env=dict(seeds, TSRL_TRAIN_SCRATCH="1"))
        # (the figures run, and fail on the scratch curves the stand-in never wrote)
        ran = set(re.findall(r"(?:done|FAILED) (\S+) \(", again.stderr))
        scratch = {f"hangzhou-train-{m}-scratch-seed{s}"
                   for m in ("tsrl", "smore", "d2sn", "deco", "dyps") for s in (0, 1)}
        self.assertEqual(ran, scratch | {"hangzhou-eval-full", "figures"}, again.stderr)
        self.assertIn("--model " + os.path.join(self.out, "table2", "hangzhou", "runs",
                                                "scratch", "tsrl", "seed-0"),
                      self.script("hangzhou-eval-full"))
        with open(os.path.join(self.out, "paper.yaml")) as f:
            self.assertEqual(f.read(), "budget: smoke\ncities: hangzhou\ntrain_seeds: 0,1\n"
                                       "scratch: true\n")
        # The folder keeps its scratch runs: a rerun without the variable redoes nothing.
        third = self.paper(*args, env=seeds)
        self.assertEqual(set(re.findall(r"(?:done|FAILED) (\S+) \(", third.stderr)),
                         {"figures"}, third.stderr)  # only the report, which failed before
        self.assertTrue(cloned - {"figures"} < self.done())

    def test_rollout_taught_runs_are_trained_and_flown_by_table2(self):
        env = dict(self.env, TSRL_TRAIN_SEEDS="0,1", TSRL_TRAIN_TEACHER="tsrl,dyps")
        args = ("--out", self.out, "--cities", "hangzhou", "--studies", "none")
        result = self.paper(*args, "--slurm", "--dry-run", env=env)
        self.assertEqual(result.returncode, 0, result.stderr)
        runs = os.path.join(self.out, "table2", "hangzhou", "runs")
        for method in ("tsrl", "dyps"):
            for seed in (0, 1):
                script = self.script(f"hangzhou-train-{method}-teacher-seed{seed}")
                self.assertIn("--set high.train.teacher=rollout --set high.train.dagger_rounds=2",
                              script)
                self.assertIn("--teacher-memo " + os.path.join(self.out, "cache",
                                                               "teacher-hangzhou"), script)
                self.assertIn(f"--out {os.path.join(runs, 'teacher', method, f'seed-{seed}')}",
                              script)
                self.assertIn("--model " + os.path.join(runs, "teacher", method, f"seed-{seed}"),
                              self.script("hangzhou-eval-full"))
        self.assertNotIn("hangzhou-train-smore-teacher-seed0", self.tasks())
        with open(os.path.join(self.out, "paper.yaml")) as f:
            self.assertEqual(f.read(), "budget: smoke\ncities: hangzhou\ntrain_seeds: 0,1\n"
                                       "teacher: tsrl dyps\n")
        for teacher, message in (("tsrl,nope", "no learned method 'nope'"),
                                 ("tsrl,tsrl", "names a method twice"),
                                 ("tsrl dyps", "separated by commas")):
            bad = self.paper("--out", self.out + "-bad", env=dict(self.env,
                                                                  TSRL_TRAIN_TEACHER=teacher))
            self.assertEqual(bad.returncode, 2, teacher)
            self.assertIn(message, bad.stderr)

    def test_a_task_whose_command_changed_runs_again(self):
        args = ("--out", self.out, "--cities", "hangzhou", "--studies", "none")
        self.paper(*args)
        with open(os.path.join(self.out, "done", "hangzhou-tuned")) as f:
            self.assertRegex(f.read(), r"^[0-9a-f]{64}\n$")  # the script's checksum
        # A hand-made (or older paper.sh's) empty mark counts as done.
        open(os.path.join(self.out, "done", "hangzhou-data"), "w").close()
        other_build = os.path.join(self.temporary.name, "build2")
        shutil.copytree(self.build, other_build)
        again = subprocess.run(["bash", PAPER_SH, "--build", other_build, *args],
                               capture_output=True, text=True, env=self.env, timeout=120,
                               cwd=SOURCE)
        ran = set(re.findall(r"done (\S+) \(", again.stderr))
        self.assertIn("hangzhou-tuned", ran)
        self.assertNotIn("hangzhou-data", ran)

    def test_bad_training_seeds_exit_2(self):
        # Checked before anything is written: nothing trains into seed-007, no paper.yaml
        # records the bad value, no empty --out is left holding a lock.
        for seeds, message in (("0,x", "seeds separated by commas"), ("1,1", "a seed twice"),
                               ("007", "'007' is not a seed as tsrl writes one"),
                               ("00,0", "'00' is not a seed"),
                               ("18446744073709551616", "'18446744073709551616' is not a seed"),
                               ("9000000000000001", "is not a seed"),
                               ("0,\n1", "seeds separated by commas")):
            env = dict(self.env, TSRL_TRAIN_SEEDS=seeds)
            for args in (("--slurm", "--dry-run"), ()):
                result = self.paper("--out", self.out, *args, env=env)
                self.assertEqual(result.returncode, 2, seeds)
                self.assertIn(message, result.stderr)
                self.assertFalse(os.path.exists(self.out), seeds)
        self.assertEqual(self.paper("--out", self.out, "--slurm", "--dry-run",
                                    env=dict(self.env, TSRL_TRAIN_SEEDS="9000000000000000,0")
                                    ).returncode, 0)
        result = self.paper("--out", self.out, env=dict(self.env, TSRL_TRAIN_SCRATCH="yes"))
        self.assertEqual(result.returncode, 2)
        self.assertIn("TSRL_TRAIN_SCRATCH must be 0 or 1", result.stderr)


class PaperUsageTest(StubTestCase):
    def test_bad_arguments_exit_2_naming_them(self):
        for args, env, message in (
                (["--jobs", "0"], None, "--jobs must be an integer from 1 to 1024, not '0'"),
                (["--jobs", "99999999999999999999"], None, "--jobs must be an integer from 1"),
                (["--jobs", "0x10"], None, "--jobs must be an integer from 1"),
                (["--jobs", " 5"], None, "--jobs must be an integer from 1"),
                (["--cities", "hangzhou\nshanghai"], None, "--cities holds a control character"),
                (["--cities", "hangzhou\tshanghai"], None, "--cities holds a control character"),
                (["--partition", ""], None, "--partition needs a value, not ''"),
                (["--time", ""], None, "--time needs a value, not ''"),
                (["--studies", "ablate,ablate"], None, "names a study twice"),
                (["--cities", "paris"], None, "no city preset 'paris'"),
                (["--cities", "../../x"], None, "no city preset '../../x'"),
                (["--cities", "hangzhou hangzhou"], None, "names a city twice"),
                (["--cities", " "], None, "names no city"),
                (["--frobnicate"], None, "unknown argument '--frobnicate'"),
                (["--out"], None, "--out needs a value"),
                (["--sbatch-arg", "foo"], None, "one sbatch option as --name=value"),
                (["--sbatch-arg", "--array=0-1"], None, "set --array themselves"),
                (["--build", "/nonexistent"], None, "is not a folder"),
                ([], dict(self.env, TSRL_PAPER_BUDGET="huge"), "must be default or smoke"),
                (["--dry-run"], None, "--dry-run goes with --slurm")):
            result = self.paper("--out", self.out, *args, env=env, timeout=60)
            self.assertEqual(result.returncode, 2, args)
            self.assertIn(message, result.stderr)
            self.assertFalse(os.path.exists(self.out), f"{args}: a refused run wrote --out")
        for out, message in ((os.path.join(self.temporary.name, "a\\b"), "holds a backslash"),
                             (os.path.join(self.temporary.name, "a\nb"), "control character"),
                             ("", "--out needs a value, not ''")):
            result = self.paper("--out", out)
            self.assertEqual(result.returncode, 2, out)
            self.assertIn(message, result.stderr)

    def test_a_folder_paper_sh_did_not_make_is_refused(self):
        # A city folder, a user's own report folder: nothing is written into them.
        city = os.path.join(self.temporary.name, "city")
        os.makedirs(os.path.join(city, "logs"))
        for name, text in (("orders.csv", "order_id\n"), ("paper.md", "my notes\n"),
                           ("logs/figures.log", "my log\n")):
            with open(os.path.join(city, name), "w") as f:
                f.write(text)
        before = sorted(os.listdir(city))
        result = self.paper("--out", city)
        self.assertEqual(result.returncode, 2, result.stderr)
        self.assertIn(f"--out '{city}' is not empty and holds no paper.sh run (no paper.yaml",
                      result.stderr)
        self.assertEqual(sorted(os.listdir(city)), before)
        with open(os.path.join(city, "paper.md")) as f:
            self.assertEqual(f.read(), "my notes\n")
        with open(os.path.join(city, "logs", "figures.log")) as f:
            self.assertEqual(f.read(), "my log\n")
        # A file is not a folder.
        result = self.paper("--out", os.path.join(city, "orders.csv"))
        self.assertEqual(result.returncode, 2, result.stderr)
        self.assertIn("--out '" + os.path.join(city, "orders.csv") + "' is not a folder",
                      result.stderr)
        result = self.paper("--out", os.path.join(city, "orders.csv", "x"))
        self.assertEqual(result.returncode, 2, result.stderr)
        self.assertIn("cannot be made", result.stderr)
        # An empty folder, or one a refused run left its lock in, is paper.sh's to fill.
        os.makedirs(self.out)
        open(os.path.join(self.out, ".lock"), "w").close()
        result = self.paper("--out", self.out, "--slurm", "--dry-run")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertTrue(os.path.isfile(os.path.join(self.out, "paper.yaml")))

    def test_a_hand_edited_task_script_is_not_overwritten(self):
        args = ("--out", self.out, "--slurm", "--dry-run")
        self.assertEqual(self.paper(*args).returncode, 0)
        script = os.path.join(self.out, "tasks", "hangzhou-tuned.sh")
        with open(script, "a") as f:
            f.write("echo my own step\n")
        result = self.paper(*args)
        self.assertEqual(result.returncode, 2, result.stderr)
        self.assertIn(f"{script} was edited since paper.sh wrote it", result.stderr)
        with open(script) as f:
            self.assertTrue(f.read().endswith("echo my own step\n"))
        self.assertFalse([n for n in os.listdir(os.path.dirname(script)) if n.endswith(".tmp")])
        os.rename(script, script + ".mine")  # moved away: paper.sh writes it again
        self.assertEqual(self.paper(*args).returncode, 0)
        self.assertTrue(os.path.isfile(script))

    def test_run_task_takes_a_relative_folder(self):
        self.assertEqual(self.paper("--out", self.out, "--slurm", "--dry-run").returncode, 0)
        parent, name = os.path.split(self.out)
        result = subprocess.run(["bash", PAPER_SH, "--run-task", name, "hangzhou-data"],
                                capture_output=True, text=True, env=self.env, cwd=parent,
                                timeout=60)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("hangzhou-data", self.done())
        for task, message in (("../../x", "has no task '../../x'"), ("nope", "no task 'nope'")):
            result = subprocess.run(["bash", PAPER_SH, "--run-task", self.out, task],
                                    capture_output=True, text=True, env=self.env, timeout=60)
            self.assertEqual(result.returncode, 2, task)
            self.assertIn(message, result.stderr)

    def test_another_study_on_the_same_folder_is_refused(self):
        self.assertEqual(self.paper("--out", self.out, "--slurm", "--dry-run").returncode, 0)
        other = self.paper("--out", self.out, env=dict(self.env, TSRL_PAPER_BUDGET="default"))
        self.assertEqual(other.returncode, 2)
        self.assertIn("holds a paper run with other settings", other.stderr)

    def test_a_hand_edited_city_in_paper_yaml_is_refused(self):
        os.makedirs(self.out)
        with open(os.path.join(self.out, "paper.yaml"), "w") as f:
            f.write("budget: smoke\ncities: hangzhou <img src=x>\n")
        result = self.paper("--out", self.out, "--cities", "hangzhou", timeout=60)
        self.assertEqual(result.returncode, 2)
        self.assertIn("paper.yaml: 'cities' holds '<img', not a city preset name", result.stderr)
        result = subprocess.run(["/usr/bin/python3", PAPER_MD, self.out], capture_output=True,
                                text=True)
        self.assertEqual(result.returncode, 2)
        self.assertIn("'cities' holds '<img'", result.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.out, "paper.md")))

    def test_a_city_can_be_added_to_a_folder(self):
        first = self.paper("--out", self.out, "--cities", "shanghai", "--studies", "none")
        self.assertIn("FAILED paper-md", first.stderr)  # the stand-in writes no tables
        before = self.done()
        self.assertFalse([t for t in before if t.startswith("hangzhou-")])
        second = self.paper("--out", self.out, "--cities", "hangzhou", "--studies", "none")
        with open(os.path.join(self.out, "paper.yaml")) as f:
            self.assertEqual(f.read(), "budget: smoke\ncities: shanghai hangzhou\n")
        ran = re.findall(r"done (\S+) \(", second.stderr)
        self.assertTrue(ran and all(t.startswith("hangzhou-") or t == "figures" for t in ran), ran)
        self.assertIn("shanghai-eval-full", self.done())
        # paper.md is told which cities this run was asked for (the others' tables are not run).
        with open(os.path.join(self.out, "tasks", "paper-md.sh")) as f:
            self.assertIn("--cities hangzhou", f.read())

    def test_a_spec_with_other_cells_is_named(self):
        with tempfile.TemporaryDirectory() as sweep:
            for cell in range(3):
                os.makedirs(os.path.join(sweep, f"cell-{cell:04d}"))
            result = subprocess.run(["bash", PAPER_SH, "--expect-cells", sweep, "4"],
                                    capture_output=True, text=True)
            self.assertEqual(result.returncode, 2)
            self.assertIn("has 3 cells but paper.sh schedules 4", result.stderr)

    def test_paper_md_refuses_what_it_cannot_read(self):
        with tempfile.TemporaryDirectory() as empty:
            result = subprocess.run(["/usr/bin/python3", PAPER_MD, empty], capture_output=True,
                                    text=True)
            self.assertEqual(result.returncode, 2)
            self.assertIn("is not a paper.sh folder", result.stderr)
            with open(os.path.join(empty, "paper.yaml"), "w") as f:
                f.write("budget: smoke\ncities: hangzhou\n")
            summary = os.path.join(empty, "table2", "hangzhou", "eval", "full", "summary.csv")
            os.makedirs(os.path.dirname(summary))
            with open(summary, "w") as f:
                f.write("city,method,uavs\nhangzhou,SFG,20\n")  # no profit columns
            result = subprocess.run(["/usr/bin/python3", PAPER_MD, empty], capture_output=True,
                                    text=True)
            self.assertEqual(result.returncode, 2)
            self.assertIn(f"{summary}: it has no column", result.stderr)
            result = subprocess.run(["/usr/bin/python3", PAPER_MD, empty, "--readme",
                                     os.path.join(empty, "paper.yaml")], capture_output=True,
                                    text=True)
            self.assertEqual(result.returncode, 2)
            self.assertIn("has no generated block", result.stderr)

    def test_a_named_readme_block_is_replaced_and_the_others_kept(self):
        with tempfile.TemporaryDirectory() as out:
            three_run_table2(out, "default",
                             "hangzhou,TSRL,20,99000,-0.01,-0.03,0.01,0.2,3,0.4,0.7")
            readme = os.path.join(out, "README.md")
            default = ("<!-- paper.md: begin (generated by experiments/scripts/paper_md.py; do "
                       "not edit) -->\none run's tables\n<!-- paper.md: end -->\n")
            with open(readme, "w") as f:
                f.write(default + "\n<!-- paper.md seeds: begin (generated by experiments/"
                        "scripts/paper_md.py; do not edit) -->\nold\n<!-- paper.md seeds: end "
                        "-->\ntail\n")
            result = subprocess.run(["/usr/bin/python3", PAPER_MD, out, "--readme", readme,
                                     "--block", "seeds"], capture_output=True, text=True)
            self.assertIn("replaced the generated block", result.stdout, result.stderr)
            with open(readme) as f:
                text = f.read()
            self.assertTrue(text.startswith(default), "the unnamed block changed")
            self.assertTrue(text.endswith("<!-- paper.md seeds: end -->\ntail\n"))
            self.assertNotIn("\nold\n", text)
            self.assertIn("| TSRL | 9.90 −1.0 % [−3.0, +1.0] (3 runs, P↑ 0.40, seed 70 %) |",
                          text)
            with open(readme, "a") as f:
                f.write("<!-- paper.md twice: end -->\n<!-- paper.md twice: begin (generated by "
                        "experiments/scripts/paper_md.py; do not edit) -->\n")
            for args, message in ((["--readme", readme, "--block", "Seeds!"], "--block 'Seeds!'"),
                                  (["--readme", readme, "--block", "a--"], "--block 'a--'"),
                                  (["--readme", readme, "--block", "twice"],
                                   "'<!-- paper.md twice: end -->' comes before"),
                                  (["--block", "seeds"], "--block goes with --readme"),
                                  (["--readme", readme, "--block", "other"],
                                   "no generated block: one line '<!-- paper.md other: begin")):
                result = subprocess.run(["/usr/bin/python3", PAPER_MD, out, *args],
                                        capture_output=True, text=True)
                self.assertEqual(result.returncode, 2, args)
                self.assertIn(message, result.stderr)

    def test_a_hand_edited_sessions_line_reaches_paper_md_escaped(self):
        with tempfile.TemporaryDirectory() as out:
            with open(os.path.join(out, "paper.yaml"), "w") as f:
                f.write("budget: smoke\ncities: hangzhou\n")
            with open(os.path.join(out, "timing.tsv"), "w") as f:
                f.write("hangzhou-data\t1797700000\t1.5\t0\n")
            with open(os.path.join(out, "sessions.tsv"), "w") as f:
                f.write("1797700000\t60\t3\t<script>x</script>|y\n")
            env = {k: v for k, v in os.environ.items() if k != "TSRL_PAPER_SESSION_START"}
            result = subprocess.run(["/usr/bin/python3", PAPER_MD, out], capture_output=True,
                                    text=True, env=env)
            self.assertEqual(result.returncode, 1, result.stderr)  # the tables are missing
            with open(os.path.join(out, "paper.md")) as f:
                text = f.read()
        self.assertIn("1.0 min &lt;script&gt;x&lt;/script&gt;\\|y.", text)
        self.assertNotIn("<script>", text)


if __name__ == "__main__":
    unittest.main()
