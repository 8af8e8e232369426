"""Core algorithms of the AGV planner: vehicle models, sensing, regions, planning, simulation.

Follows Liu, Jayakumar, Stein and Ersal, "An MPC algorithm with combined speed and steering
control for obstacle avoidance in autonomous ground vehicles", ASME DSCC 2015. This package never
imports ``app`` or viser.
"""
