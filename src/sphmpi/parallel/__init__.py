"""The parallel layer: communicators, launching, (later) decomposition and halos.

It never imports physics, codegen or io.  :func:`comm.world` gives a serial
communicator that never imports mpi4py unless the process was started by an MPI
launcher.
"""
