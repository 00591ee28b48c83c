"""The generation pipeline, in import order (each module imports only those above it):

- ``threads``: the one-thread environment of every process that builds scenes;
- ``errors``: what a run reports (:class:`GenerateError`, :class:`SceneFailure`,
  :class:`RunStoppedError`);
- ``locks``: one lock file per shard being rendered, for runs sharing a folder;
- ``events``: tasks and events between the generator and its workers, and the failure record;
- ``progress``: the progress bar and the per-scene log;
- ``work``: one scene and one shard, on any :class:`~datagen.pipeline.work.Renderer`;
- ``workers``: the worker process of the local pool;
- ``executors``: in this process, the local pool, Ray;
- ``generate``: the driver (recipe lock, resume, dispatch, ``dataset.json``).
"""
