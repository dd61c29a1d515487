"""Signal processing: velocity estimation, smoothing, test windows and error metrics."""
