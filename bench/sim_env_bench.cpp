// placeholder: BM_EnvStep is being written
