"""The paper's walking math: geometry, force model, posing, gait, footholds, motions."""
