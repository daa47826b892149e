"""The mechanics of the glue: bonds and their section properties (``bonds``, ``torsion``), the loads an
intact piece's bonds carry and how close they are to breaking (``stress``), and merging small pieces
(``merge``). Pure numpy over a ``Fracture``; the runtimes (``bullet``, ``physx``) and the writers read it."""
