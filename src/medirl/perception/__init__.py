"""Visual encoder: frame -> feature maps on the patch grid, and the feature cache."""
