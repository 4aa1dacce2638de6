"""The synthetic dash-cam world with simulated attentive drivers (the embedded default)."""
