"""The HTTP and WebSocket API: routers, schemas and dependency wiring."""
