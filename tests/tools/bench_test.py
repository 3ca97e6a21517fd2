"""tools/bench's table and docs writer, on canned Google Benchmark reports (no benchmark runs)."""
import importlib.machinery
import importlib.util
import os
import sys
import tempfile
import unittest

sys.dont_write_bytecode = True  # no __pycache__ in the source tree

ROOT = sys.argv.pop(1) if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "../..")
_loader = importlib.machinery.SourceFileLoader("bench", os.path.join(ROOT, "tools", "bench"))
_spec = importlib.util.spec_from_loader("bench", _loader)
bench = importlib.util.module_from_spec(_spec)
_loader.exec_module(bench)


def entry(name, agg, cpu, real, unit="ns", **counters):
    e = {"name": f"{name}_{agg}", "run_name": name, "run_type": "aggregate",
         "aggregate_name": agg, "repetitions": 3, "threads": 1, "iterations": 10,
         "real_time": real, "cpu_time": cpu, "time_unit": unit}
    e.update(counters)
    return e


REPORT = {"benchmarks": [
    entry("BM_Project", "mean", 1100.0, 1200.0),
    entry("BM_Project", "median", 1000.0, 1050.0, p99_us=2.5),
    entry("BM_ProjectBaseline", "median", 3.0, 3.1, unit="us"),
    entry("BM_Touch/baseline", "median", 0.5, 0.6, unit="ms"),
    entry("BM_Touch", "median", 25.0, 30.0, unit="us"),
    entry("BM_Lonely/baseline", "median", 10.0, 10.0),
]}


class Rows(unittest.TestCase):
    def test_only_medians_in_nanoseconds(self):
        rows = bench.rows_from_json("bench_x", REPORT)
        self.assertEqual([r["name"] for r in rows],
                         ["BM_Project", "BM_ProjectBaseline", "BM_Touch/baseline", "BM_Touch",
                          "BM_Lonely/baseline"])
        self.assertEqual(rows[0]["cpu_ns"], 1000.0)
        self.assertEqual(rows[1]["cpu_ns"], 3000.0)
        self.assertEqual(rows[2]["real_ns"], 600000.0)
        self.assertEqual(rows[0]["counters"], {"p99_us": 2.5})


class Table(unittest.TestCase):
    def setUp(self):
        self.lines = bench.make_table(bench.rows_from_json("bench_x", REPORT)).splitlines()

    def row(self, name):
        return next(line for line in self.lines if f"| {name} |" in line)

    def test_baseline_ratio_is_on_cpu_time_against_the_same_stem(self):
        self.assertIn("baseline: 3.00x the time of ours", self.row("BM_ProjectBaseline"))
        self.assertIn("baseline: 20.00x the time of ours", self.row("BM_Touch/baseline"))

    def test_ours_has_no_ratio_and_a_lonely_baseline_none(self):
        self.assertNotIn("baseline:", self.row("BM_Project"))
        self.assertNotIn("baseline:", self.row("BM_Lonely/baseline"))

    def test_times_and_counters_are_printed(self):
        self.assertIn("| 1.00 us | 1.05 us |", self.row("BM_Project"))
        self.assertIn("p99_us=2.5", self.row("BM_Project"))
        self.assertIn("| 500.00 us | 600.00 us |", self.row("BM_Touch/baseline"))

    def test_header_and_one_row_per_median(self):
        self.assertTrue(self.lines[0].startswith("| binary | benchmark |"))
        self.assertEqual(len(self.lines), 2 + 5)


class Docs(unittest.TestCase):
    def test_replaces_only_the_generated_block(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "BENCHMARKS.md")
            with open(path, "w") as f:
                f.write(f"# B\n\nbefore\n\n{bench.BEGIN}\nold stamp\n\nold table\n{bench.END}\n\n"
                        "after\n")
            bench.write_docs(path, "new stamp", "| new |")
            text = open(path).read()
            self.assertEqual(text, f"# B\n\nbefore\n\n{bench.BEGIN}\nnew stamp\n\n| new |\n"
                                   f"{bench.END}\n\nafter\n")
            self.assertEqual(os.listdir(d), ["BENCHMARKS.md"])  # no temporary left behind

    def test_appends_a_block_where_there_is_none(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "BENCHMARKS.md")
            with open(path, "w") as f:
                f.write("# B\n\nhand-written\n")
            bench.write_docs(path, "stamp", "| t |")
            text = open(path).read()
            self.assertTrue(text.startswith("# B\n\nhand-written\n\n## All benchmarks (generated)"))
            self.assertIn(f"{bench.BEGIN}\nstamp\n\n| t |\n{bench.END}\n", text)


if __name__ == "__main__":
    unittest.main()
