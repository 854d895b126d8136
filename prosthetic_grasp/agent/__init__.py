"""The learner: Soft Actor-Critic (the paper's equations (1)-(4)), its networks, replay buffers and normalization."""
