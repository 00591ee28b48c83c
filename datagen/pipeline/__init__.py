"""The generation pipeline: the driver (``generate``), the executors that run shards, the worker
processes and the progress display."""
