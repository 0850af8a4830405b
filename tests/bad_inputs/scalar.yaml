just a sentence, not a problem
