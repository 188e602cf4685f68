"""JumpER offline trainer (pure Python over numpy/torch/MuJoCo; never imports rclpy)."""
