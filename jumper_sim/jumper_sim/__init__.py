"""JumpER simulator: MuJoCo Go2, terrains, batched physics for training, and sim_node (ROS only in node.py)."""
