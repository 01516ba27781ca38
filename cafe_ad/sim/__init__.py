"""Closed-loop simulation with nuPlan's semantics (devkit ``nuplan/planning/simulation``).

Interfaces: ``state`` (containers), ``planner`` (Planner ABC and its inputs), ``history``
(SimulationHistory for the metrics). Machinery: ``scenario`` (a scenario read from a log),
``controller`` (LQR + kinematic bicycle), ``observations`` (log replay / IDM agents),
``simulator`` (the loop), ``runner`` (many scenarios in parallel).
"""
