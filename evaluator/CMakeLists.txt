# evaluator: being written
