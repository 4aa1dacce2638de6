"""Eye-tracking preprocessing: gaps, outliers, fixation detection, frame alignment."""
