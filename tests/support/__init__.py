"""Helpers shared by the tests, scripts and benchmarks: a raw viser websocket client, the app as a subprocess, browser driving, a bare viser server."""
