"""Simulated bogie roller rig node: the core multibody model behind the rig_msgs topic contract."""
