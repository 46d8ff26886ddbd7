# @package _global_
# CS-LSTM's schedule (Deo & Trivedi 2018), what model/predictor.yaml and trainer/cpu.yaml set:
# MSE pre-training of the true maneuver's mode without the cross-entropy, then NLL of that mode
# plus the maneuver cross-entropy (weight 1), Adam at a constant learning rate, clip 10.
# The other files of this group change one thing of it or a few (docs/training.md, "Recipe").
