"""The browser viewer: the scene as the page draws it (`scene`), a finished run's replay
(`replay`), and the live view (`live`, with its `feed`, `watcher`, `server` and the
check of its `sockets`); the page itself is `static/`."""
