// A shared library that exports no offroad entry point.
extern "C" int some_unrelated_function() { return 42; }
