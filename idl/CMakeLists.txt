# idl: being written
