"""Independent reference implementations the tests compare the generated code against."""
