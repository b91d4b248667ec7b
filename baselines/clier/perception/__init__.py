"""CLIER's perception on the vision track: instance segmentation, attributes, pose and tracking from RGB-D."""
