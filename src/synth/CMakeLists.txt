# module synth: sources are added by its issue
