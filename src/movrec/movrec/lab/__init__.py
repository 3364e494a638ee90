"""Evaluation and benchmarks: the thesis experiments, development sets, replay-eval's analysis and report, house-eval,
scale-bench, early recognition on bags, online and Autotag benches, real recordings and open-set evaluation."""
