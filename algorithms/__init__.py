"""The method and its building blocks: pure torch + numpy, no environment, no I/O."""
