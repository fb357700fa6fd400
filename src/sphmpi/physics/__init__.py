"""Physics terms, one file each: ``physics/<family>/<variant>.py`` defines ``TERM``.

Terms are pure declarations (:class:`sphmpi.physics.term.Term`); they import only
the standard library and :mod:`sphmpi.config`.  :mod:`sphmpi.registry` imports a
term's module only when a scene names it.
"""
