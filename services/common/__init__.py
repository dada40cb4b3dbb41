"""The runtime every service shares: settings, gRPC/HTTP bootstrap, interceptors, metrics and logs.

Imports no single service (DESIGN.md §3), so any service can be built on it alone.
"""
