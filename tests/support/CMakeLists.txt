# Test and benchmark support: a WebSocket client for driving a server.
