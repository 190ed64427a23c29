// Filled in by the change that lands the live runner.
