# The front end: services, job store, blob store, auth, scheduler.
