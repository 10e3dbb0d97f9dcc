"""Jobs built from the library: the demo, the network a job runs on, and the backend choice
that lets rendering work on a machine without a display."""
