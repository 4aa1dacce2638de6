"""Maximum-entropy IRL engine over a grid MDP of image patches."""
