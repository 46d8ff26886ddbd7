_target_: gava_lab.data.datamodule.TrajectoryDataModule
batch_size: 128
eval_batch_size: 512
features: [x, y, speed, accel]   # x, y first; any of x y speed accel lane vehicle_class automation
lon_classes: 2                   # 3 = STDAN's normal/braking/accelerating
num_workers: 0
seed: ${seed}
mmap: true
# validation: a fixed random subset of the val split, drawn once with val_subset_seed (null: all);
# the campaign budget's size
val_subset: 10240
val_subset_seed: 0
# data efficiency: train on the samples of this share of the training vehicles (null: all), a
# permutation drawn with train_subset_seed (null: the run's seed), nested across shares
train_fraction: null
train_subset_seed: null
# an epoch trains at least this many batches (null: one pass): a train split with fewer full
# batches is passed over again in fresh orders, so that a small train_fraction keeps the budget's
# steps per epoch (the data_efficiency campaign sets the campaign budget's 500)
min_epoch_batches: null
