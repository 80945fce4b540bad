# Local runs (make demo): at most 2 cores on this machine; one thread per simulation.
cores: 2
printshellcmds: false
rerun-incomplete: true
keep-going: false
latency-wait: 5
