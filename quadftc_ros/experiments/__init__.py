"""Experiments: campaigns, Monte Carlo studies, the detector campaign, the thesis reproduction and
the benchmarks. The only package that runs both the ROS graph and the batch engine."""
