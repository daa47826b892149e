"""USD in and out: solids from prims and mesh files (``source``, ``tessellate``), the stage a build writes
(``author`` with the shard writers ``shardcrate``/``shardspecs``, the joints ``bondlayer``, the crate
encoder ``crate``), writing layers safely (``save``, ``sidecars``) on worker processes (``workers``), and
reading a written stage back (``info``, ``preview``)."""
