# agent: being written
