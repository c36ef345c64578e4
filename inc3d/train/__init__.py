"""Training of the learned methods: losses, curriculum, input-noise augmentation, checkpoints."""
