"""Command-line tools of the movement recognition workspace: train, evaluate, experiments, bags, launch."""
