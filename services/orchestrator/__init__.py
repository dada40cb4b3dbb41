"""The orchestrator: runs the paper's loop for a user's prompt over the planner, perception, controller and robot."""
