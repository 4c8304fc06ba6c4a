//! System tests: drive the real `bikeloop` binary.
