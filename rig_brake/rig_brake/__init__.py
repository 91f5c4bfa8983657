"""PI slip brake controller node, closing the loop over the rig_msgs topics."""
