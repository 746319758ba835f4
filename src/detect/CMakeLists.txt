# module detect: sources are added by its issue
