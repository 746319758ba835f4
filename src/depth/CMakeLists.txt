# module depth: sources are added by its issue
