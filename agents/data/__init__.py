"""Training samples from ``vtg_gym.dataset`` episodes: body-frame windows, noise masks, splits,
frame stores, shared-frame batches, statistics, and a synthetic fixture writer."""
