"""The dataset format and its tools: shard writer and reader, codecs, validation, previews, stats,
co-visibility. Nothing here imports bpy."""
