# module pipeline: sources are added by its issue
