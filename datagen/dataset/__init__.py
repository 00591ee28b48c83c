"""The dataset format and its tools: member names and encoding (``format``), shard writer and
readers (``shards``), byte codecs, validation, previews, stats, co-visibility. Nothing here
imports bpy."""
