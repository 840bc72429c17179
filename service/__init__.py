"""The VAORA reward service: http/ (app, routes, edge), pool/ (workers), work/ (per-item work),
commands/ (the `vaora` CLI), vaora/ (the pure reward functions)."""
