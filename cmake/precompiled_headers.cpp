// An empty source: the object libraries of CMakeLists.txt that only compile a precompiled header.
