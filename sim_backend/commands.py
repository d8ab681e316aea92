"""The simulator's and the lab's ``stoch-pi`` subcommands, as a table the runtime's command line reads through
the ``stoch_pi.commands`` entry point only when a command is not its own (so ``stoch-pi run`` on the robot
imports none of them). Each module's ``main(argv)`` parses its own arguments."""

COMMANDS = {
    "learn": ("sim_backend.lab.learn", "learn a gait in simulation (ARS), log it and extract its kMPs"),
    "kmp": ("sim_backend.lab.kmp.cli", "offline kMP analysis: extract, derive, compare, report, paper, bench"),
    "telemetry": ("sim_backend.lab.telemetry_plot", "look at a run's telemetry: plot"),
    "search-foot-path": ("sim_backend.lab.foot_path_search", "search a scripted source gait's foot path"),
    "log-source": ("sim_backend.lab.source_log", "log a scripted source gait's joint angles for kmp extract"),
    "reshape": ("sim_backend.lab.reshape", "reshape a derived gait over the library's kMPs until it walks"),
    "search-turning": ("sim_backend.lab.turning_search", "turning synergies and speed curves for a library"),
    "bench-randomised": ("sim_backend.lab.randomised", "every gait's speed, nominal and on randomised robots"),
    "bench-steering": ("sim_backend.lab.steering_bench", "steering figures: tracking, hold, course, step, arcs"),
    "bench-stanford": ("sim_backend.lab.stanford_bench", "the whole tick beside StanfordQuadruped's controller"),
    "bench-identify": ("sim_backend.lab.identify_bench", "identification on robots that differ from the model"),
    "adapt": ("sim_backend.lab.adapt", "re-fit a library's gaits to the robot a profile describes"),
    "bench-adapt": ("sim_backend.lab.adapt_bench", "adapted gaits on identified robots, beside the shipped"),
    "build-library": ("sim_backend.lab.build_library", "build the whole gait library from the simulator alone"),
    "check-library": ("sim_backend.lab.check_library", "which shipped gait files a rebuild would change"),
    "emulated-calibration": ("sim_backend.emulated", "write the emulated robot's own calibration file"),
    "write-urdf": ("sim_backend.model", "regenerate the simulated robot's URDF from its model"),
}
