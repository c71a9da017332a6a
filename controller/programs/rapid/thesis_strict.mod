! The thesis's loop (appendix B, corrected) with the frame checked before the robot moves: the twin's
! strict variant. A frame is one line "X:Y:Z" (a final CR LF or LF allowed) of three numbers; anything else
! is skipped with an ErrWrite warning "Frame skipped" and a TPWrite line, and the robot does not move. A
! buffer that cannot be opened is skipped the same way. The handshake is the thesis's.

MODULE StrictModule

    TASK PERS wobjdata Wobj_camera:=[FALSE,TRUE,"",[[0,0,0],[1,0,0,0]],[[0,0,2000],[0,0.707106781,0.707106781,0]]];

    CONST robtarget pHome:=[[-277.49,158.75,1495.41],[0.978243,-0.000442788,-0.00037621,0.207462],[-1,0,0,0],
        [9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];

    CONST string folder:="pc1:/Users/Ignacio/Documents/MATLAB/";
    ! The buffer's file name, a parameter of the program (the twin sets it: twin consumer --buffer).
    PERS string bufferFile:="Coordinates.txt";

    PROC main()
        VAR num X;
        VAR num Y;
        VAR num Z;
        VAR string line;
        VAR string rest;
        VAR bool opened;
        VAR robtarget pCurrent;
        VAR num UPDATE;

        MoveL pHome, v100, fine, tool0\WObj:=Wobj_camera;
        WHILE TRUE DO
            UPDATE:=0;
            WHILE UPDATE=0 DO
                IF IsFile(folder + "semaphoreA.txt")=FALSE THEN
                    WaitTime 0.01;
                ELSE
                    RemoveFile folder + "semaphoreA.txt";
                    ReadFrame line, rest, opened;
                    CopyFile folder + "Copy.txt", folder + "semaphoreB.txt";
                    IF opened THEN
                        IF ParseFrame(line, rest, X, Y, Z) UPDATE:=1;
                    ENDIF
                ENDIF
            ENDWHILE
            pCurrent:=CRobT(\Tool:=tool0 \WObj:=Wobj_camera);
            MoveJ Offs(pCurrent, X, Y, Z), v100, z5, tool0\WObj:=Wobj_camera;
        ENDWHILE
    ENDPROC

    ! The buffer's first line (CR removed) and what follows it (EOF when nothing does).
    PROC ReadFrame(VAR string line, VAR string rest, VAR bool opened)
        VAR iodev file;

        opened:=FALSE;
        Open folder + bufferFile, file\Read;
        line:=ReadStr(file\RemoveCR);
        rest:=ReadStr(file);
        Close file;
        opened:=TRUE;
    ERROR
        IF ERRNO=ERR_FILEOPEN THEN
            Skip "ERR_FILEOPEN: the buffer cannot be opened";
            RETURN;
        ENDIF
        RAISE;
    ENDPROC

    ! Three numbers separated by ':' and nothing else; X, Y and Z change only when all three convert.
    FUNC bool ParseFrame(string line, string rest, INOUT num X, INOUT num Y, INOUT num Z)
        VAR num c1;
        VAR num c2;
        VAR num n;
        VAR num vx;
        VAR num vy;
        VAR num vz;
        VAR string f1;
        VAR string f2;
        VAR string f3;

        IF line="EOF" THEN
            Skip "the buffer is empty";
            RETURN FALSE;
        ENDIF
        IF rest<>"EOF" THEN
            Skip "more than one line, or a line over 80 characters";
            RETURN FALSE;
        ENDIF
        n:=StrLen(line);
        c1:=StrFind(line, 1, ":");
        IF c1>n THEN
            Skip "no ':' in the frame (three fields expected)";
            RETURN FALSE;
        ENDIF
        c2:=StrFind(line, c1 + 1, ":");
        IF c2>n THEN
            Skip "two fields in the frame (three expected)";
            RETURN FALSE;
        ENDIF
        IF c2<n THEN
            IF StrFind(line, c2 + 1, ":")<=n THEN
                Skip "more than three fields in the frame";
                RETURN FALSE;
            ENDIF
        ENDIF
        f1:=StrPart(line, 1, c1 - 1);
        f2:=StrPart(line, c1 + 1, c2 - c1 - 1);
        f3:=StrPart(line, c2 + 1, n - c2);
        IF NOT (Numeric(f1) AND Numeric(f2) AND Numeric(f3)) THEN
            Skip "a field is not a number";
            RETURN FALSE;
        ENDIF
        IF NOT (StrToVal(f1, vx) AND StrToVal(f2, vy) AND StrToVal(f3, vz)) THEN
            Skip "a field does not convert to a num";
            RETURN FALSE;
        ENDIF
        X:=vx;
        Y:=vy;
        Z:=vz;
        RETURN TRUE;
    ENDFUNC

    ! Only the characters of a number, and at least one digit (StrToVal decides the rest).
    FUNC bool Numeric(string f)
        IF StrLen(f)=0 RETURN FALSE;
        IF StrFind(f, 1, STR_DIGIT + ".+-eE"\NotInSet)<=StrLen(f) RETURN FALSE;
        RETURN StrFind(f, 1, STR_DIGIT)<=StrLen(f);
    ENDFUNC

    PROC Skip(string reason)
        ErrWrite\W, "Frame skipped", reason\RL2:="the robot does not move";
        TPWrite "Frame skipped: " + reason;
    ENDPROC

ENDMODULE
