"""NVIDIA PhysX on the CPU as a second engine (``pip install 'usdfracture[physx]'``: ovphysx and
ovstage, NVIDIA's licences): run a stage as written, read the bodies back, count broken joints.
Nothing here imports ovphysx until a session opens."""
