# server: being written
