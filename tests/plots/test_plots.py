"""Tests of the figure scripts in experiments/plots and of experiments/scripts/figures.sh, on
tiny hand-made CSVs in the formats of docs/formats.md. Run with /usr/bin/python3 (Debian's, with
matplotlib): /usr/bin/python3 -m unittest -v tests/plots/test_plots.py"""

import importlib.util
import os
import subprocess
import sys
import tempfile
import unittest

HAVE_MATPLOTLIB = importlib.util.find_spec("matplotlib") is not None

SOURCE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PLOTS = os.path.join(SOURCE, "experiments", "plots")
FIGURES_SH = os.path.join(SOURCE, "experiments", "scripts", "figures.sh")
PYTHON = "/usr/bin/python3"
ENV = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")

SUMMARY_HEADER = ("city,synthetic,method,uavs,profit_mean,profit_std,delta_vs_best_baseline,"
                  "delta_ci_low,delta_ci_high,decision_ms,profit_over_ub,days,seeds")
RESULTS_HEADER = ("city,synthetic,method,uavs,date,seed,profit,sensing_profit,delivery_profit,"
                  "energy_cost,orders_total,orders_done,orders_late,orders_unserved,"
                  "sensing_total,sensing_done,sensing_expired,energy_kj,upper_bound,"
                  "decision_ms_p50,decision_ms_p99")
CURVE_HEADER = ("step,episode_return,policy_loss,value_loss,entropy,approx_kl,clipfrac,"
                "explained_var,energy_per_km,late_rate,sps")
SWEEP_TAIL = ("city,method,uavs,profit_mean,profit_std,delta_vs_best_baseline,delta_ci_low,"
              "delta_ci_high,decision_ms,days,seeds")
STEPS_HEADER = ("date,seed,t_min,uav,status,x_m,y_m,lng,lat,airspeed_mpm,groundspeed_mpm,"
                "flight_min,wind_u_ms,wind_v_ms,energy_j,battery_kj")
EVENTS_HEADER = "date,seed,t_min,uav,event,order_id,task_id,x_m,y_m,lng,lat"
# summary.csv and results.csv of a tsrl that flies several training runs (docs/formats.md §6)
RUNS_TAIL = (",runs,train_std,profit_iqm,p_improve,p_improve_low,p_improve_high,"
             "delta_interval,train_share")
RUNS_SUMMARY_HEADER = SUMMARY_HEADER + RUNS_TAIL
RUNS_RESULTS_HEADER = RESULTS_HEADER.replace(",seed,", ",seed,train_seed,")
DEPOT = (120.2, 30.27)
DAY_1, DAY_2 = "2022-07-22", "2022-07-23"


def write(path, header, rows):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as handle:
        handle.write("\n".join([header] + rows) + "\n")


def summary_rows(city):
    rows = []
    for uavs in (20, 25):
        rows.append(f"{city},true,SFG,{uavs},{45000 + uavs * 10},1400,,,,0.005,0.75,2,1")
        rows.append(f"{city},true,DFG,{uavs},44900,1300,-0.002,-0.004,-0.001,0.006,0.74,2,1")
        rows.append(f"{city},true,TSRL,{uavs},45100,1500,0.001,-0.003,0.004,0.9,0.75,2,1")
    return rows


def runs_summary_rows(city):
    """SFG (a heuristic, one run) and TSRL and TSRL (scratch) over three training runs each,
    whose Δ intervals are the two-level bootstrap."""
    rows = []
    for uavs in (20, 25):
        rows.append(f"{city},true,SFG,{uavs},45000,1400,,,,0.005,0.75,2,1,1,,45000,,,,,")
        rows.append(f"{city},true,TSRL,{uavs},45100,1500,0.002,-0.01,0.015,0.9,0.75,2,1,3,900,"
                    "45050,0.55,0.3,0.8,two-level-bootstrap,0.7")
        rows.append(f"{city},true,TSRL (scratch),{uavs},40000,2500,-0.11,-0.2,-0.05,0.9,0.66,2,1,"
                    "3,2000,40100,0.1,0,0.3,two-level-bootstrap,0.9")
    return rows


def with_one_run(row):
    """A row of summary_rows as a tsrl that writes the runs columns writes it for one run."""
    has_delta = row.split(",")[6] != ""
    return row + (",1,,45000,0.5,0.2,0.8,paired-t," if has_delta else ",1,,45000,,,,,")


def runs_results_rows(city, profits):
    """results.csv rows, one per (method, train_seed, day) with the profits given in that
    order: profits = {(method, train_seed): [profit per day]} (train_seed '' = a heuristic)."""
    rows = []
    for (method, train_seed), days in profits.items():
        for day, profit in enumerate(days):
            rows.append(f"{city},true,{method},20,2022-07-{22 + day},0,{train_seed},{profit},9000,"
                        f"50000,900,250,250,7,0,20,17,3,90000,60000,0.005,0.007")
    return rows


# Profits for the performance profiles, by hand at τ = 2.5 (×10⁴ cents): SFG 2 of 4 above;
# TSRL's run 0 2 of 2 and run 1 2 of 4, so 0.75 with each run weighted equally (pooling the six
# episodes would give 4/6).
PROFILE_PROFITS = {
    ("SFG", ""): [10000, 20000, 30000, 40000],
    ("TSRL", "0"): [30000, 50000],
    ("TSRL", "1"): [10000, 20000, 30000, 40000],
}


def results_rows(city):
    rows = []
    for method in ("SFG", "DFG", "TSRL"):
        for uavs in (20, 25):
            for date in (DAY_1, DAY_2):
                rows.append(f"{city},true,{method},{uavs},{date},0,58000,9000,50000,900,250,"
                            f"250,7,0,20,17,3,90000,60000,0.005,0.007")
    return rows


def curve_rows(stage_two, shift=0):
    """40 updates; `shift` raises the episode return (another training seed's curve)."""
    rows = []
    for update in range(1, 41):
        row = (f"{update * 256},{100 + update + shift},-0.01,0.5,{0.4 - update * 0.005},"
               f"{0.001 * update},0.05,{update / 50},19000,0.05,10000")
        if stage_two:  # profit 0 = no day finished since the previous row
            row += f",800,{0 if update % 4 else 45000 + update}"
        rows.append(row)
    return rows


def sweep_rows(grid_values):
    rows = []
    for cell, value in enumerate(grid_values):
        for method, delta in (("SFG", ",,"), ("TSRL", "0.01,-0.005,0.02")):
            rows.append(f"{cell},{value},hangzhou,{method},20,{45000 + cell * 100},1400,{delta},"
                        f"0.5,10,3")
    return rows


def ablation_rows(city):
    return [f"{city},{variant},{uavs},{45000 - index * 300},1400,{delta},{low},{high}"
            for uavs in (20, 25)
            for index, (variant, delta, low, high) in enumerate([
                ("TSRL", "", "", ""), ("w/o SD", "-0.01", "-0.02", "-0.005"),
                ("w/o SR", "-0.004", "-0.01", "0.002"), ("w/o VS", "0.002", "-0.003", "0.006")])]


def runtime_rows(city):
    return [f"{city},{method},{uavs},{base * uavs / 20}"
            for method, base in (("TSRL", 0.9), ("w/o SD", 2.5)) for uavs in (20, 25, 30)]


# Sensing tasks done per (day, UAV) by each method of the trace. The spread between the methods
# is largest for UAV 2 on DAY_2 (0 against 3), so that is the case study's default.
TASKS_DONE = {
    "A": {(DAY_1, 0): 1, (DAY_1, 1): 1, (DAY_1, 2): 0, (DAY_2, 0): 2, (DAY_2, 1): 0, (DAY_2, 2): 0},
    "B-learned": {(DAY_1, 0): 1, (DAY_1, 1): 2, (DAY_1, 2): 1, (DAY_2, 0): 1, (DAY_2, 1): 1,
                  (DAY_2, 2): 3},
}


def task_position(task):
    return 120.1 + 0.01 * task, 30.2 + 0.005 * task


def trace_events(done):
    """events.csv rows: every UAV takes and senses its tasks; one more task expires unassigned
    and one expires after being assigned to UAV 2."""
    rows = []
    for date in (DAY_1, DAY_2):
        task = 0
        for uav in range(3):
            for _ in range(done[(date, uav)]):
                lng, lat = task_position(task)
                rows.append(f"{date},0,{400 + task},{uav},sensing_assigned,,{task},0,0,{lng},{lat}")
                rows.append(f"{date},0,{420 + task},{uav},sensing_done,,{task},0,0,{lng},{lat}")
                task += 1
            rows.append(f"{date},0,380,{uav},order_delivered,o{uav},,10,10,120.25,30.3")
        lng, lat = task_position(task)
        rows.append(f"{date},0,500,2,sensing_assigned,,{task},0,0,{lng},{lat}")
        rows.append(f"{date},0,900,2,sensing_expired,,{task},0,0,{lng},{lat}")
        lng, lat = task_position(task + 1)
        rows.append(f"{date},0,900,-1,sensing_expired,,{task + 1},0,0,{lng},{lat}")
    return rows


def trace_steps():
    rows = []
    for date in (DAY_1, DAY_2):
        for t_min in (365, 370, 375, 380):
            for uav in range(3):
                at_depot = t_min == 365
                x, y, lng, lat = (0, 0, *DEPOT) if at_depot else (500, 800, 120.21, 30.28)
                rows.append(f"{date},0,{t_min},{uav},{'IDLE' if at_depot else 'DELIVERING'},"
                            f"{x},{y},{lng},{lat},600,600,5,1,1,1000,900")
    return rows


def write_seed_runs(folder, stage_two, shifts):
    """folder/seed-<s>/curve.csv, one per shift, as table2.sh writes them with TSRL_TRAIN_SEEDS."""
    header = CURVE_HEADER + (",macro_reward,profit" if stage_two else "")
    for seed, shift in enumerate(shifts):
        write(os.path.join(folder, f"seed-{seed}", "curve.csv"), header,
              curve_rows(stage_two, shift))


def make_root(root):
    """A folder laid out like out/: table2/<city>, ablate/<city>, sweeps/<name> and a trace.
    Shanghai's speed results and Stage II run are missing, as after an interrupted table2.sh.
    Hangzhou also has an eval/full over training runs, DECO trained over two seeds both cloned
    and from scratch, and TSRL from scratch once beside its one cloned run."""
    for city in ("hangzhou", "shanghai"):
        base = os.path.join(root, "table2", city)
        for folder in ("table2", "speed"):
            write(os.path.join(base, "eval", folder, "summary.csv"), SUMMARY_HEADER,
                  summary_rows(city))
        write(os.path.join(base, "eval", "table2", "results.csv"), RESULTS_HEADER,
              results_rows(city))
        write(os.path.join(base, "runs", "low", "curve.csv"), CURVE_HEADER, curve_rows(False))
    base = os.path.join(root, "table2", "hangzhou")
    write(os.path.join(base, "eval", "speed", "results.csv"), RESULTS_HEADER,
          results_rows("hangzhou"))
    write(os.path.join(base, "runs", "tsrl", "curve.csv"), CURVE_HEADER + ",macro_reward,profit",
          curve_rows(True))
    write(os.path.join(base, "eval", "full", "summary.csv"), RUNS_SUMMARY_HEADER,
          runs_summary_rows("hangzhou"))
    write(os.path.join(base, "eval", "full", "results.csv"), RUNS_RESULTS_HEADER,
          runs_results_rows("hangzhou", PROFILE_PROFITS))
    write_seed_runs(os.path.join(base, "runs", "deco"), True, [0, 30])
    write_seed_runs(os.path.join(base, "runs", "scratch", "deco"), True, [-50, -20])
    write(os.path.join(base, "runs", "scratch", "tsrl", "curve.csv"),
          CURVE_HEADER + ",macro_reward,profit", curve_rows(True, -40))
    for city in ("hangzhou", "shanghai"):
        write(os.path.join(root, "ablate", city, "ablation.csv"),
              "city,variant,uavs,profit_mean,profit_std,delta_vs_tsrl,delta_ci_low,delta_ci_high",
              ablation_rows(city))
        write(os.path.join(root, "ablate", city, "runtime.csv"), "city,method,uavs,decision_ms",
              runtime_rows(city))
    write(os.path.join(root, "sweeps", "shape", "sweep.csv"),
          "cell,high.reward.lambda_shape," + SWEEP_TAIL, sweep_rows(["0", "1e-05", "0.001"]))
    trace = os.path.join(root, "trace")
    for method, done in TASKS_DONE.items():
        write(os.path.join(trace, f"{method}_u3", "steps.csv"), STEPS_HEADER, trace_steps())
        write(os.path.join(trace, f"{method}_u3", "events.csv"), EVENTS_HEADER, trace_events(done))
    return trace


def run_script(script, *args):
    return subprocess.run([PYTHON, os.path.join(PLOTS, script), *args], capture_output=True,
                          text=True, env=ENV, timeout=120)


def plots_module(name):
    """A module of experiments/plots imported into the test, to look at what it computes and
    draws; without writing __pycache__ into the source tree."""
    sys.dont_write_bytecode = True
    if PLOTS not in sys.path:
        sys.path.insert(0, PLOTS)
    return importlib.import_module(name)


def legend_texts(fig):
    return [text.get_text() for legend in fig.legends for text in legend.get_texts()]


def same_png(test, first, second):
    with open(first, "rb") as one, open(second, "rb") as other:
        test.assertEqual(one.read(), other.read(), f"{first} and {second} differ")


class InputsTestCase(unittest.TestCase):
    """A temporary folder with every input (make_root) and the checks both test classes use."""

    @classmethod
    def setUpClass(cls):
        cls.temp = tempfile.TemporaryDirectory()
        cls.root = cls.temp.name
        cls.trace = make_root(cls.root)

    @classmethod
    def tearDownClass(cls):
        cls.temp.cleanup()

    def assert_figure(self, stem):
        for extension in ("pdf", "png"):
            path = f"{stem}.{extension}"
            self.assertTrue(os.path.isfile(path), f"{path} not written")
            self.assertGreater(os.path.getsize(path), 1000, f"{path} is (nearly) empty")

    def assert_usage_error(self, result, *fragments):
        self.assertEqual(result.returncode, 2, result.stderr)
        for fragment in fragments:
            self.assertIn(fragment, result.stderr)


# Two classes, registered as two ctest entries so that they run in parallel: each figure costs
# about a second of matplotlib.
@unittest.skipUnless(HAVE_MATPLOTLIB, "matplotlib is not installed for this python")
class FiguresScriptTest(InputsTestCase):
    """experiments/scripts/figures.sh over the whole folder, which runs every plot script."""

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.figures_run = subprocess.run(["bash", FIGURES_SH, cls.root], capture_output=True,
                                         text=True, env=ENV, timeout=300)

    def test_figures_sh_draws_every_figure(self):
        self.assertEqual(self.figures_run.returncode, 0, self.figures_run.stderr)
        figures = os.path.join(self.root, "figures")
        stems = ["table2_profit", "table2_latency", "speed_profit", "ablation", "table3_runtime",
                 "hangzhou_table2_breakdown", "hangzhou_speed_breakdown",
                 "shanghai_table2_breakdown", "low_curve_hangzhou", "low_curve_shanghai",
                 "low_curve_overlay", "tsrl_curve_hangzhou",
                 "sweep_shape_high-reward-lambda_shape_profit",
                 "sweep_shape_high-reward-lambda_shape_delta", "case_study_trace"]
        for stem in stems:
            self.assert_figure(os.path.join(figures, stem))
            self.assertIn(os.path.join(figures, stem), self.figures_run.stdout)

    def test_figures_sh_notes_what_is_missing(self):
        speed_results = os.path.join(self.root, "table2", "shanghai", "eval", "speed",
                                     "results.csv")
        self.assertIn(f"skipped breakdown: no {speed_results}", self.figures_run.stdout)
        self.assertFalse(os.path.exists(os.path.join(self.root, "figures",
                                                     "tsrl_curve_overlay.pdf")))

    def test_figures_sh_draws_the_figures_over_training_runs(self):
        self.assertEqual(self.figures_run.returncode, 0, self.figures_run.stderr)
        figures = os.path.join(self.root, "figures")
        # eval/full's bars and both evals' profiles (table2's results.csv predates train_seed);
        # DECO over two seeds, cloned beside scratch; TSRL's one cloned run beside its scratch one
        for stem in ["full_profit", "full_profiles", "table2_profiles",
                     "deco_seeds_curve_hangzhou", "tsrl_seeds_curve_hangzhou"]:
            self.assert_figure(os.path.join(figures, stem))
            self.assertIn(os.path.join(figures, stem), self.figures_run.stdout)
        # the one-run figure of TSRL is drawn as before; shanghai has no Stage II runs at all
        self.assert_figure(os.path.join(figures, "tsrl_curve_hangzhou"))
        self.assertFalse([name for name in os.listdir(figures) if "seeds_curve_shanghai" in name])
        self.assertNotIn("skipped training curves over seeds", self.figures_run.stdout)
        self.assertNotIn("skipped performance profiles", self.figures_run.stdout)

    def test_figures_sh_on_an_empty_folder(self):
        with tempfile.TemporaryDirectory() as empty:
            result = subprocess.run(["bash", FIGURES_SH, empty], capture_output=True, text=True,
                                    env=ENV, timeout=60)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("skipped Table 2 bars", result.stdout)
        self.assertIn("skipped case study", result.stdout)
        self.assertIn("skipped full Table 2 bars: no <city>/eval/full/summary.csv", result.stdout)
        self.assertIn("skipped performance profiles: no <city>/eval/table2/results.csv",
                      result.stdout)
        self.assertIn("skipped training curves over seeds", result.stdout)
        self.assertIn("figures written", result.stdout)

    def test_case_study_default_is_the_uav_whose_sensing_differs_most(self):
        # figures.sh ran plot_case_study.py on the trace without --uav, --date or --seed
        self.assertIn(f"case: UAV 2 on {DAY_2} (episode seed 0): chosen as the UAV and day whose "
                      "sensing count differs most between the methods (0 to 3 tasks), 3 UAVs",
                      self.figures_run.stdout)


@unittest.skipUnless(HAVE_MATPLOTLIB, "matplotlib is not installed for this python")
class PlotScriptsTest(InputsTestCase):
    """The plot scripts one by one: output places, choices and input errors."""

    def test_default_output_is_next_to_the_input(self):
        summary = os.path.join(self.root, "table2", "hangzhou", "eval", "table2", "summary.csv")
        result = run_script("plot_table2.py", summary)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assert_figure(os.path.join(os.path.dirname(summary), "table2_profit"))

    def test_case_study_given_uav_picks_its_most_different_day(self):
        # UAV 1 differs by 1 on both days; the tie goes to DAY_1, where more tasks were sensed
        result = run_script("plot_case_study.py", self.trace, "--uav", "1", "--out", self.root,
                            "--name", "cs_uav1")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn(f"case: UAV 1 on {DAY_1} (episode seed 0): chosen as the day whose",
                      result.stdout)

    def test_missing_column_names_file_and_column(self):
        path = os.path.join(self.root, "bad", "summary.csv")
        write(path, SUMMARY_HEADER.replace(",profit_std", ""), [])
        self.assert_usage_error(run_script("plot_table2.py", path),
                                f"plot_table2.py: error: {path}: missing column 'profit_std'")
        path = os.path.join(self.root, "bad", "sweep.csv")
        write(path, "cell,high.k," + SWEEP_TAIL.replace(",seeds", ""), [])
        self.assert_usage_error(run_script("plot_sweep.py", path),
                                f"plot_sweep.py: error: {path}: missing column 'seeds'")
        trace = os.path.join(self.root, "bad_trace")
        events = os.path.join(trace, "A_u3", "events.csv")
        write(events, EVENTS_HEADER.replace(",task_id", ""), [])
        write(os.path.join(trace, "A_u3", "steps.csv"), STEPS_HEADER, [])
        self.assert_usage_error(run_script("plot_case_study.py", trace),
                                f"plot_case_study.py: error: {events}: missing column 'task_id'")

    def assert_one_line_error(self, result, script, message):
        """Exit 2 with one line on stderr, `script: error: message`, and no traceback."""
        self.assert_usage_error(result, f"{script}: error: {message}")
        self.assertEqual(result.stderr.count("\n"), 1, result.stderr)

    def test_bad_values_are_one_line_errors_naming_the_file(self):
        folder = os.path.join(self.root, "bad_values")
        one_summary_row = summary_rows("hangzhou")[0]  # SFG at 20 UAVs
        runs_row = runs_summary_rows("hangzhou")[1]  # TSRL over three runs
        summary = os.path.join(folder, "summary.csv")
        for script, header, rows, message in (
                ("plot_table2.py", SUMMARY_HEADER, [], f"{summary}: no rows, only a header"),
                ("plot_table2.py", RUNS_SUMMARY_HEADER, [runs_row.replace(",3,900,", ",inf,900,")],
                 f"{summary}:2: column 'runs': not a whole number: 'inf'"),
                ("plot_table2.py", SUMMARY_HEADER, [one_summary_row.replace(",20,", ",20.5,")],
                 f"{summary}:2: column 'uavs': not a whole number: '20.5'"),
                ("plot_table2.py", SUMMARY_HEADER, [one_summary_row.replace(",1400,", ",nan,")],
                 f"{summary}:2: column 'profit_std': not a finite number: 'nan'"),
                ("plot_ablation.py", "city,variant,uavs,profit_mean,profit_std,delta_vs_tsrl,"
                 "delta_ci_low,delta_ci_high", [], f"{summary}: no rows, only a header"),
                ("plot_latency.py", "city,method,uavs,decision_ms", ["hangzhou,TSRL,20,inf"],
                 f"{summary}:2: column 'decision_ms': not a finite number: 'inf'"),
                ("plot_breakdown.py", RESULTS_HEADER, [], f"{summary}: no rows, only a header"),
                ("plot_profiles.py", RESULTS_HEADER,
                 [results_rows("hangzhou")[0].replace(",58000,", ",1e999,")],
                 f"{summary}:2: column 'profit': not a finite number: '1e999'"),
                ("plot_sweep.py", "cell,high.k," + SWEEP_TAIL, [],
                 f"{summary}: no rows, only a header"),
                ("plot_sweep.py", "cell,high.k," + SWEEP_TAIL,
                 [sweep_rows(["5"])[0].replace(",10,3", ",10,3.5")],
                 f"{summary}:2: column 'seeds': not a whole number: '3.5'"),
                ("plot_curves.py", CURVE_HEADER, [curve_rows(False)[0].replace("256,", "nan,", 1)],
                 f"{summary}:2: column 'step': not a finite number: 'nan'")):
            with self.subTest(script=script, message=message):
                write(summary, header, rows)
                self.assert_one_line_error(run_script(script, summary), script, message)
        with open(summary, "wb") as handle:
            handle.write(SUMMARY_HEADER.encode() + b"\nhangzhou,true,SFG\xff,20\n")
        self.assert_one_line_error(run_script("plot_table2.py", summary), "plot_table2.py",
                                   f"{summary}: not UTF-8 text")
        trace = os.path.join(folder, "trace")
        events = os.path.join(trace, "A_u3", "events.csv")
        write(events, EVENTS_HEADER, [row.replace(",0,", ",1.5,", 1)
                                      for row in trace_events(TASKS_DONE["A"])])
        write(os.path.join(trace, "A_u3", "steps.csv"), STEPS_HEADER, trace_steps())
        self.assert_one_line_error(run_script("plot_case_study.py", trace), "plot_case_study.py",
                                   f"{events}:2: column 'seed': not a whole number: '1.5'")

    def test_a_name_is_drawn_as_the_text_it_is(self):
        summary = os.path.join(self.root, "dollar", "summary.csv")
        write(summary, SUMMARY_HEADER, [row.replace(",TSRL,", ",$\\frac{$,")
                                        for row in summary_rows("hangzhou")])
        result = run_script("plot_table2.py", summary)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assert_figure(os.path.join(os.path.dirname(summary), "table2_profit"))

    def test_missing_file_is_named(self):
        path = os.path.join(self.root, "nowhere", "ablation.csv")
        self.assert_usage_error(run_script("plot_ablation.py", path),
                                f"plot_ablation.py: error: {path}: no such file")

    def test_sweep_with_two_grid_keys_needs_x(self):
        path = os.path.join(self.root, "two_keys", "sweep.csv")
        write(path, "cell,high.k,low.lr," + SWEEP_TAIL,
              [row.replace(",hangzhou", ",3e-4,hangzhou", 1) for row in sweep_rows([5, 10])])
        self.assert_usage_error(run_script("plot_sweep.py", path), "high.k, low.lr", "--x")
        result = run_script("plot_sweep.py", path, "--x", "high.k")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assert_figure(os.path.join(os.path.dirname(path), "sweep_profit"))

    def test_table2_bars_over_training_runs(self):
        tp = plots_module("tsrlplots")
        summary = os.path.join(self.root, "table2", "hangzhou", "eval", "full", "summary.csv")
        fig = tp.profit_bars(tp.read_table(summary, []).rows, "method", "delta_vs_best_baseline",
                             "the best baseline")
        self.assertEqual(legend_texts(fig), ["SFG", "TSRL (3 runs)", "TSRL (scratch, 3 runs)",
                                             "± std of the training runs' means"])
        self.assertIn("two-level bootstrap", fig._suptitle.get_text())
        # the thick bars: ± train_std around the mean of the runs' means, on the two runs'
        # methods only (one per fleet size), none on SFG
        thick = sorted(tuple(segment[:, 1].round(4)) for collection in fig.axes[0].collections
                       if collection.get_linewidth()[0] == tp.SPREAD_WIDTH
                       for segment in collection.get_segments())
        self.assertEqual(thick, [(3.8, 4.2)] * 2 + [(4.42, 4.6)] * 2)
        tp.plt.close(fig)
        result = run_script("plot_table2.py", summary, "--out", self.root, "--name", "runs_bars")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assert_figure(os.path.join(self.root, "runs_bars"))

    def test_old_summary_plots_as_a_one_run_summary_with_the_new_columns(self):
        # the same numbers with runs = 1 everywhere (paired-t intervals): the same picture, so a
        # summary.csv written before the columns existed plots as it always did
        folder = os.path.join(self.root, "one_run")
        write(os.path.join(folder, "new", "summary.csv"), RUNS_SUMMARY_HEADER,
              [with_one_run(row) for row in summary_rows("hangzhou")])
        write(os.path.join(folder, "old", "summary.csv"), SUMMARY_HEADER,
              summary_rows("hangzhou"))
        for age in ("old", "new"):
            result = run_script("plot_table2.py", os.path.join(folder, age, "summary.csv"))
            self.assertEqual(result.returncode, 0, result.stderr)
        same_png(self, os.path.join(folder, "old", "table2_profit.png"),
                 os.path.join(folder, "new", "table2_profit.png"))
        tp = plots_module("tsrlplots")
        fig = tp.profit_bars(tp.read_table(os.path.join(folder, "old", "summary.csv"), []).rows,
                             "method", "delta_vs_best_baseline", "the best baseline")
        self.assertEqual(legend_texts(fig), ["SFG", "DFG", "TSRL"])
        self.assertEqual(fig._suptitle.get_text(), "mean ± std over days × seeds; in each bar "
                         "its Δ vs the best baseline, * = 95 % paired interval excludes 0")
        tp.plt.close(fig)

    def test_profile_values_against_a_hand_count(self):
        profiles = plots_module("plot_profiles")
        results = os.path.join(self.root, "table2", "hangzhou", "eval", "full", "results.csv")
        rows = profiles.tp.read_table(results, profiles.COLUMNS).rows
        cell = profiles.cell_runs(rows)[("hangzhou", 20)]
        self.assertEqual(len(cell["TSRL"]), 2)
        self.assertEqual(profiles.fraction_above(cell["SFG"], 2.5), 0.5)
        self.assertEqual(profiles.fraction_above(cell["TSRL"], 2.5), 0.75)  # not 4/6: by run
        self.assertEqual(profiles.fraction_above(cell["TSRL"], 3.0), 0.375)  # J > τ, strictly
        self.assertEqual(profiles.fraction_above(cell["TSRL"], 0.5), 1.0)
        # the drawn step curve has these values; its legend counts the runs
        fig = profiles.profiles_figure(rows)
        lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
        for method, expected in (("SFG", 0.5), ("TSRL", 0.75)):
            xs, ys = lines[method].get_xdata(), lines[method].get_ydata()
            last_step = max(index for index, x in enumerate(xs) if x <= 2.5)
            self.assertEqual(ys[last_step], expected, method)
        self.assertEqual(legend_texts(fig), ["SFG", "TSRL (2 runs)"])
        profiles.tp.plt.close(fig)
        # the band over runs: drawing run 0 twice gives 1.0, run 1 twice 0.5 (a quarter of the
        # draws each), and it is the same band on every call
        low, high = profiles.bootstrap_band(cell["TSRL"], [2.5])
        self.assertEqual((low[0], high[0]), (0.5, 1.0))
        self.assertIsNone(profiles.bootstrap_band(cell["SFG"], [2.5]))
        again = profiles.bootstrap_band(cell["TSRL"], [0.5, 2.5, 3.0, 4.5])
        self.assertEqual([list(band) for band in again],
                         [list(band) for band in profiles.bootstrap_band(
                             cell["TSRL"], [0.5, 2.5, 3.0, 4.5])])

    def test_profiles_input_errors_name_the_file(self):
        path = os.path.join(self.root, "bad", "results.csv")
        write(path, RUNS_RESULTS_HEADER.replace(",profit,", ",profit_j,"), [])
        self.assert_usage_error(run_script("plot_profiles.py", path),
                                f"plot_profiles.py: error: {path}: missing column 'profit'")
        results = os.path.join(self.root, "table2", "hangzhou", "eval", "full", "results.csv")
        self.assert_usage_error(run_script("plot_profiles.py", results, "--method", "DECO"),
                                f"{results}: no method 'DECO' (it has SFG, TSRL)")
        result = run_script("plot_profiles.py", results, "--method", "TSRL", "--out", self.root,
                            "--name", "tsrl_profile")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assert_figure(os.path.join(self.root, "tsrl_profile"))

    def test_curves_over_seeds_are_banded(self):
        curves = plots_module("plot_curves")
        deco = os.path.join(self.root, "table2", "hangzhou", "runs", "deco")
        runs = curves.Runs(deco, "hangzhou")
        self.assertEqual(len(runs.curves), 2)
        # seed 1's return is seed 0's + 30: the mean is 15 above seed 0, the band 30 wide
        steps, mean, low, high = runs.band("episode_return")
        seed_0 = 100 + steps / 256
        self.assertTrue(((mean - seed_0).round(9) == 15).all())
        self.assertTrue(((high - low).round(9) == 30).all())
        result = run_script("plot_curves.py", "--runs", deco, "--scratch",
                            os.path.join(os.path.dirname(deco), "scratch", "deco"), "--label",
                            "hangzhou", "--out", self.root, "--name", "deco_seeds")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assert_figure(os.path.join(self.root, "deco_seeds_hangzhou"))

    def test_curves_of_a_single_run_folder_plot_as_before(self):
        folder = os.path.join(self.root, "table2", "hangzhou", "runs", "tsrl")
        for name, inputs in (("as_file", [os.path.join(folder, "curve.csv")]),
                             ("as_folder", ["--runs", folder])):
            result = run_script("plot_curves.py", *inputs, "--out",
                                os.path.join(self.root, name), "--label", "tsrl")
            self.assertEqual(result.returncode, 0, result.stderr)
        same_png(self, os.path.join(self.root, "as_file", "training_curve_tsrl.png"),
                 os.path.join(self.root, "as_folder", "training_curve_tsrl.png"))

    def test_curves_draw_the_ppo_diagnostics_a_run_filled(self):
        folder = os.path.join(self.root, "diagnostics")
        header = (CURVE_HEADER + ",macro_reward,profit,null_rate,sfg_agreement,grad_norm,adv_mean,"
                  "adv_std,lr,grad_cosine,epochs,critic_only,kl_anchor")
        rows = [row + f",0.{update % 10},0.8,{2 + update % 3},0,{update},3e-4,,4,0,"
                for update, row in enumerate(curve_rows(True), 1)]
        write(os.path.join(folder, "curve.csv"), header, rows)
        curves = plots_module("plot_curves")
        curve = curves.Curve(os.path.join(folder, "curve.csv"), "run")
        drawn = [panel.column for panel in curve.diagnostic_panels]
        # grad_cosine and kl_anchor were not measured (empty): no panel of nothing
        self.assertEqual(drawn, ["grad_norm", "adv_std", "lr", "epochs", "null_rate",
                                 "sfg_agreement"])
        self.assertEqual(list(curve.series["adv_std"][1][:3]), [1.0, 2.0, 3.0])
        result = run_script("plot_curves.py", os.path.join(folder, "curve.csv"), "--diagnostics")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assert_figure(os.path.join(folder, "training_curve_diagnostics"))
        # a curve.csv from before the columns: the curves, and a note instead of a figure
        old = os.path.join(self.root, "old_curve")
        write(os.path.join(old, "curve.csv"), CURVE_HEADER, curve_rows(False))
        result = run_script("plot_curves.py", os.path.join(old, "curve.csv"), "--diagnostics")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("no diagnostics columns", result.stderr)
        self.assertFalse(os.path.exists(os.path.join(old, "training_curve_diagnostics.png")))

    def test_curves_folder_errors(self):
        empty = os.path.join(self.root, "runs_empty", "deco")
        os.makedirs(empty, exist_ok=True)
        self.assert_usage_error(run_script("plot_curves.py", "--runs", empty),
                                f"{empty}: no curve.csv and no seed-<s>/curve.csv")
        both = os.path.join(self.root, "runs_both", "deco")
        write_seed_runs(both, False, [0])
        write(os.path.join(both, "curve.csv"), CURVE_HEADER, curve_rows(False))
        self.assert_usage_error(run_script("plot_curves.py", "--runs", both),
                                f"{both}: holds both curve.csv and seed-<s> runs")
        # a seed still to start is left out with a note; the others are drawn
        partial = os.path.join(self.root, "runs_partial", "deco")
        write_seed_runs(partial, False, [0, 5])
        os.makedirs(os.path.join(partial, "seed-2"))
        result = run_script("plot_curves.py", "--runs", partial, "--scratch", both)
        self.assert_usage_error(result, f"{both}: holds both")
        result = run_script("plot_curves.py", "--runs", partial)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn(f"note: {os.path.join(partial, 'seed-2', 'curve.csv')}: no such file",
                      result.stderr)
        self.assert_figure(os.path.join(partial, "training_curve"))


if __name__ == "__main__":
    unittest.main()
