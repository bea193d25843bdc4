"""Strategies: how the environment manipulation task is decomposed and searched.

``task_graph_model`` builds the paper's environment manipulation task graph (Okada et
al., IROS 2004, section V) cheaply from free-space regions and enumerates its routes.
"""
