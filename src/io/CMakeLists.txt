# module io: sources are added by its issue
