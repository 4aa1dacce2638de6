"""MEDIRL model: foveated state, reward network, policy and prediction."""
