!=====
! THESIS: ""Visual-based Guidance System for a 6-DOF Robot"
! HAMK University of Applied Sciences
!=====

MODULE MainModule

    !GLOBAL VARIABLES

    !Work object equivalent to the left camera one
    TASK PERS wobjdata
Wobj_camera:=[FALSE,TRUE,"", [[0,0,0],[1,0,0,0]], [[0,0,2000],
[0,0.707106781,0.707106781,0]]];

    !Initial point for the program
    CONST robtarget pHome:= [[-277.49,158.75,1495.41],[0.978243,-
0.000442788,-0.00037621, 0.207462],[-1,0,0,0],
[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];

    !The buffer's file name, a parameter of the program (the twin sets it: twin consumer --buffer; appendix B
    !opens the literal "Coordinates.txt", and appendix A's MATLAB writes "Coordenadas.txt")
    PERS string bufferFile:="Coordinates.txt";

!MAIN PROCESS
PROC main()

    !PROCESS VARIABLES

    !Variables for NFS communication handling
    VAR iodev file;
    VAR iodev semaphoreA;
    VAR iodev semaphoreB;

    !Variables for received coordinates managing
    VAR num X;
    VAR num Y;
    VAR num Z;
    VAR string str1;
    VAR string str2;
    VAR string str3;
    VAR bool ok1;
    VAR bool ok2;
    VAR bool ok3;

    !Targets for the robot
    VAR robtarget pCurrent;

    !Variables for the semaphores
    VAR num semA;
    VAR num semB;

    !Auxiliar variable for the reception loop
    VAR num UPDATE;

    !MOVEMENT TO THE INITIAL POINT
    MoveL pHome, v100, fine, tool0\Wobj:=Wobj_camera;



!MAIN LOOP
WHILE TRUE DO

    !Reinitialize reception loop
    UPDATE:=0;

    !LOOP FOR NFS RECEPTION
    WHILE UPDATE=0 DO

        !CHECK SEMAPHORE A
        IF IsFile
("pc1:/Users/Ignacio/Documents/MATLAB/semaphoreA.txt")= FALSE THEN

            WaitTime 0.01;
            UPDATE:=0;

        ELSE

            !DELETE SEMAPHORE A
            RemoveFile
"pc1:/Users/Ignacio/Documents/MATLAB/semaphoreA.txt";

            !COORDINATES RECEPTION
            Open
"pc1:"\File:="Users/Ignacio/Documents/MATLAB/" + bufferFile, file\Read;

            str1:=ReadStr(File, \Delim:=":");
            str2:=ReadStr(File, \Delim:=":");
            str3:=ReadStr(File, \Delim:=":");
            ok1:=StrToVal(str1, X);
            ok2:=StrToVal(str2, Y);
            ok3:=StrToVal(str3, Z);
            Close file;

            !CREATE SEMAPHORE B
            CopyFile "pc1:/Users/Ignacio/Documents/MATLAB/Copy.txt",
"pc1:/Users/Ignacio/Documents/MATLAB/semaphoreB.txt";

            UPDATE:=1;

        ENDIF

    ENDWHILE      !END NFS RECEPTION LOOP

    !MOVEMET TO THE RECEIVED TARGET POINT

    pCurrent := CRobT(\Tool:=tool0 \Wobj:=Wobj_camera);
    MoveJ Offs(pCurrent, X, Y, Z), v100, z5, tool0\Wobj:=Wobj_camera;

ENDWHILE      !END MAIN LOOP

ENDPROC      !END MAIN PROCESS

ENDMODULE    !END MODULE
