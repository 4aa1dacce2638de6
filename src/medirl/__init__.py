"""medirl: driver visual attention with Maximum Entropy Deep Inverse Reinforcement Learning."""

__version__ = "0.1.0"
